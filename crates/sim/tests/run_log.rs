//! What the closed-loop runner logs to MCAP is read back equal to its own traces.

use poise_log::{read_log, Column, LoggerConfig, McapLogger};
use poise_sim::LogObserver;
use poise_sim::{run, Disturbance, RunConfig, Scenario};

#[test]
fn a_logged_run_reads_back_equal_to_its_traces() {
    let dir = std::env::temp_dir().join(format!("poise-run-log-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("run.mcap");
    let config = RunConfig::default();
    let mut log_config = LoggerConfig::new(config.controller.params.n);
    log_config.axis_names = vec!["x".into(), "y".into()];
    let mut observer = LogObserver::new(McapLogger::create(&path, log_config).unwrap());
    let pushes = [Disturbance::impulse(2.4, 1.0), Disturbance::constant(0.05)];
    let result = run(&Scenario::walk_10s_2d(), &pushes, &config, &mut observer, None).unwrap();
    let summary = observer.into_inner().finish().unwrap();
    assert_eq!(summary.dropped, 0);
    assert_eq!(summary.written as usize, result.t.len());

    let data = read_log(&path).unwrap();
    assert!(data.truncated.is_none());
    let state = data.channel("/state").unwrap();
    assert_eq!(state.numbers("t").unwrap(), result.t.as_slice());
    for (axis, trace) in ["x", "y"].iter().zip(&result.axes) {
        let col = |channel: &str, field: &str| {
            data.channel(channel)
                .unwrap()
                .numbers(&format!("{axis}.{field}"))
                .unwrap_or_else(|| panic!("{channel} {axis}.{field}"))
                .to_vec()
        };
        // Bit-exact: JSON round-trips f64.
        assert_eq!(col("/state", "x"), trace.x);
        assert_eq!(col("/state", "xd"), trace.xd);
        assert_eq!(col("/state", "p"), trace.p);
        assert_eq!(col("/state", "cp"), trace.cp);
        assert_eq!(col("/reference", "pmin"), trace.pmin);
        assert_eq!(col("/reference", "cp_ref"), trace.cp_ref);
        assert_eq!(col("/command", "cop_rate_applied"), trace.cop_rate_applied);
        assert_eq!(col("/command", "next_cop"), trace.next_cop);
        assert_eq!(col("/disturbance", "a_ext"), trace.a_ext);
        assert_eq!(col("/solver", "solve_time_us"), trace.solve_time_us);
        let solver = data.channel("/solver").unwrap();
        match solver.columns.get(&format!("{axis}.status")) {
            Some(Column::Texts(s)) => {
                let expected: Vec<&str> = trace.status.iter().map(|s| s.label()).collect();
                assert_eq!(s.iter().map(String::as_str).collect::<Vec<_>>(), expected);
            }
            other => panic!("status column: {other:?}"),
        }
        // The predicted COP of the horizon: its first entry is the command's next COP.
        match data
            .channel("/command")
            .unwrap()
            .columns
            .get(&format!("{axis}.predicted_cop"))
        {
            Some(c @ Column::Arrays { shape, .. }) => {
                assert_eq!(shape.as_slice(), &[config.controller.params.n]);
                for (i, next) in trace.next_cop.iter().enumerate() {
                    assert_eq!(c.row(i).unwrap()[0], *next);
                }
            }
            other => panic!("predicted_cop column: {other:?}"),
        }
    }
}
