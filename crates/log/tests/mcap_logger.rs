//! MCAP logging: round trip, a full ring, a killed writer and Ctrl-C (DESIGN §8, §9).
//!
//! The child-process tests re-execute this test binary with an environment variable
//! naming the file; the child test functions do nothing when it is unset.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

use poise_log::{
    install_interrupt_flag, read_log, Column, LogData, LogSample, LogSink, LoggerConfig, McapLogger, NoLog, WhenFull,
    GROUPS,
};

const N: usize = 250;

fn temp_path(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("poise-log-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// xorshift64*: deterministic values spread over many magnitudes and both signs.
struct Rng(u64);

impl Rng {
    fn next_u64(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }

    /// A finite f64 with a random 52-bit mantissa and an exponent in 2^[-40, 40].
    fn value(&mut self) -> f64 {
        let bits = self.next_u64();
        let exponent = (bits >> 52) % 81;
        let sign = bits >> 63;
        f64::from_bits((sign << 63) | ((1023 - 40 + exponent) << 52) | (bits & ((1 << 52) - 1)))
    }
}

const STATUSES: [&str; 3] = ["Solved", "MaxIterations", "Infeasible"];
const SOURCES: [&str; 2] = ["Qp", "FastPath"];

fn synthetic(k: usize, rng: &mut Rng, sample: &mut LogSample) {
    sample.t = k as f64 * 0.01;
    for (i, a) in sample.axes.iter_mut().enumerate() {
        a.x = rng.value();
        a.xd = rng.value();
        a.xdd = rng.value();
        a.p = rng.value();
        a.cp = rng.value();
        a.pref = rng.value();
        a.cp_ref = rng.value();
        a.pmin = rng.value();
        a.pmax = rng.value();
        a.u0 = rng.value();
        a.cop_rate_cmd = rng.value();
        a.cop_rate_applied = rng.value();
        a.next_cop = rng.value();
        for v in a.predicted_cop.iter_mut() {
            *v = rng.value();
        }
        a.status = STATUSES[(k + i) % STATUSES.len()];
        a.source = SOURCES[k % SOURCES.len()];
        a.iterations = (k * 7 + i) as u32;
        a.solve_time_us = rng.value().abs();
        // A NaN now and then: written as null, read back as NaN.
        a.primal_residual = if k % 97 == 3 { f64::NAN } else { rng.value() };
        a.a_ext = rng.value();
        if k == 1 {
            // Extremes: the smallest subnormal, the largest finite, -0.0, 0.1 + 0.2.
            (a.x, a.xd, a.xdd, a.p) = (5e-324, f64::MAX, -0.0, 0.1 + 0.2);
        }
    }
}

fn same(a: f64, b: f64) -> bool {
    a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan())
}

fn assert_numbers(data: &LogData, topic: &str, field: &str, want: &[f64]) {
    let got = data
        .channel(topic)
        .and_then(|c| c.numbers(field))
        .unwrap_or_else(|| panic!("{topic} {field} missing"));
    assert_eq!(got.len(), want.len(), "{topic} {field}: length");
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        assert!(same(*g, *w), "{topic} {field}[{i}]: read {g:e}, wrote {w:e}");
    }
}

#[test]
fn round_trip_is_exact() {
    let path = temp_path("round_trip.mcap");
    let config = LoggerConfig {
        capacity: 1024,
        ..LoggerConfig::new(N)
    };
    let mut logger = McapLogger::create(&path, config).unwrap();
    let mut rng = Rng(0x9E37_79B9_7F4A_7C15);
    let mut written = Vec::new();
    let mut sample = LogSample::new(N, 2);
    for k in 0..1000 {
        synthetic(k, &mut rng, &mut sample);
        assert!(logger.record(&sample));
        written.push(sample.clone());
    }
    let summary = logger.finish().unwrap();
    assert_eq!((summary.recorded, summary.dropped, summary.written), (1000, 0, 1000));
    assert_eq!(summary.messages, 5000);
    eprintln!("1000 ticks x 2 axes x N={N}: {} bytes", summary.bytes);

    let data = read_log(&path).unwrap();
    assert_eq!(data.truncated, None);
    assert_eq!(data.messages, 5000);
    let topics: Vec<_> = data.channels.keys().cloned().collect();
    let mut want_topics: Vec<_> = GROUPS.iter().map(|g| g.topic().to_owned()).collect();
    want_topics.sort();
    assert_eq!(topics, want_topics);

    let t: Vec<f64> = written.iter().map(|s| s.t).collect();
    for topic in &want_topics {
        assert_numbers(&data, topic, "t", &t);
        let channel = data.channel(topic).unwrap();
        let ns: Vec<u64> = t.iter().map(|t| (t * 1e9).round() as u64).collect();
        assert_eq!(channel.log_time_ns, ns, "{topic} log times");
    }
    type Field = fn(&poise_log::AxisSample) -> f64;
    let fields: [(&str, &str, Field); 17] = [
        ("/state", "x", |a| a.x),
        ("/state", "xd", |a| a.xd),
        ("/state", "xdd", |a| a.xdd),
        ("/state", "p", |a| a.p),
        ("/state", "cp", |a| a.cp),
        ("/reference", "pref", |a| a.pref),
        ("/reference", "cp_ref", |a| a.cp_ref),
        ("/reference", "pmin", |a| a.pmin),
        ("/reference", "pmax", |a| a.pmax),
        ("/command", "u0", |a| a.u0),
        ("/command", "cop_rate_cmd", |a| a.cop_rate_cmd),
        ("/command", "cop_rate_applied", |a| a.cop_rate_applied),
        ("/command", "next_cop", |a| a.next_cop),
        ("/solver", "iterations", |a| f64::from(a.iterations)),
        ("/solver", "solve_time_us", |a| a.solve_time_us),
        ("/solver", "primal_residual", |a| a.primal_residual),
        ("/disturbance", "a_ext", |a| a.a_ext),
    ];
    for (axis_index, axis) in ["x", "y"].into_iter().enumerate() {
        for (topic, field, get) in fields {
            let want: Vec<f64> = written.iter().map(|s| get(&s.axes[axis_index])).collect();
            assert_numbers(&data, topic, &format!("{axis}.{field}"), &want);
        }
        let solver = data.channel("/solver").unwrap();
        for (name, get) in [
            ("status", (|a| a.status) as fn(&poise_log::AxisSample) -> &str),
            ("source", |a| a.source),
        ] {
            let got = solver.columns[&format!("{axis}.{name}")].texts().unwrap();
            let want: Vec<&str> = written.iter().map(|s| get(&s.axes[axis_index])).collect();
            assert_eq!(got, want.as_slice(), "{axis}.{name}");
        }
        let predicted = &data.channel("/command").unwrap().columns[&format!("{axis}.predicted_cop")];
        assert!(matches!(predicted, Column::Arrays { .. }) && predicted.shape() == Some(&[N][..]));
        assert_eq!(predicted.len(), 1000);
        for (k, s) in written.iter().enumerate() {
            let row = predicted.row(k).unwrap();
            let exact = row
                .iter()
                .zip(&s.axes[axis_index].predicted_cop)
                .all(|(g, w)| same(*g, *w));
            assert!(exact, "{axis}.predicted_cop row {k} differs");
        }
    }
    std::fs::remove_file(&path).ok();
}

#[test]
fn no_log_keeps_nothing_and_the_logger_can_move_to_a_control_thread() {
    fn is_send<T: Send>() {}
    is_send::<McapLogger>();
    let mut sink = NoLog;
    assert!(!sink.enabled());
    assert!(!sink.record(&LogSample::new(N, 2)));
    assert!(!sink.record_with(|_| panic!("NoLog must not call fill")));
}

#[test]
fn one_axis_logs_one_axis() {
    let path = temp_path("one_axis.mcap");
    let config = LoggerConfig {
        axis_names: vec!["x".to_owned()],
        capacity: 16,
        ..LoggerConfig::new(3)
    };
    let mut logger = McapLogger::create(&path, config).unwrap();
    for k in 0..10 {
        logger.record_with(|s| {
            s.t = k as f64;
            s.axes[0].x = 2.0 * k as f64;
            s.axes[0].predicted_cop.copy_from_slice(&[1.0, 2.0, k as f64]);
        });
    }
    drop(logger); // Drop finalises too.
    let data = read_log(&path).unwrap();
    assert_eq!(data.truncated, None);
    let state = data.channel("/state").unwrap();
    assert!(state.columns.keys().all(|k| k == "t" || k.starts_with("x.")));
    let want: Vec<f64> = (0..10).map(|k| 2.0 * k as f64).collect();
    assert_eq!(state.numbers("x.x").unwrap(), want.as_slice());
    let predicted = &data.channel("/command").unwrap().columns["x.predicted_cop"];
    assert_eq!(predicted.row(9).unwrap(), &[1.0, 2.0, 9.0]);
    std::fs::remove_file(&path).ok();
}

#[test]
fn bad_config_is_an_error() {
    let path = temp_path("bad.mcap");
    for config in [
        LoggerConfig {
            capacity: 0,
            ..LoggerConfig::new(N)
        },
        LoggerConfig {
            axis_names: vec![],
            ..LoggerConfig::new(N)
        },
        LoggerConfig {
            axis_names: vec!["x".into(), "x".into()],
            ..LoggerConfig::new(N)
        },
    ] {
        assert!(McapLogger::create(&path, config).is_err());
    }
    assert!(read_log(temp_path("does-not-exist.mcap")).is_err());
    std::fs::write(&path, b"not an mcap file").unwrap();
    assert!(read_log(&path).is_err());
    std::fs::remove_file(&path).ok();
}

#[test]
fn full_ring_drops_and_counts() {
    let path = temp_path("full_ring.mcap");
    let config = LoggerConfig {
        capacity: 4,
        ..LoggerConfig::new(N)
    };
    let mut logger = McapLogger::create(&path, config).unwrap();
    let mut kept = Vec::new();
    // Far faster than the writer serialises 2 x 250 floats, so the pool runs dry.
    for k in 0..10_000 {
        if logger.record_with(|s| s.t = k as f64) {
            kept.push(k as f64);
        }
    }
    assert!(logger.dropped() > 0, "a pool of 4 never ran out");
    assert_eq!(logger.recorded() + logger.dropped(), 10_000);
    let summary = logger.finish().unwrap();
    assert_eq!(summary.written, summary.recorded);
    let data = read_log(&path).unwrap();
    assert_numbers(&data, "/state", "t", &kept);
    std::fs::remove_file(&path).ok();
}

#[test]
fn a_full_ring_that_waits_loses_nothing() {
    // The same pool of 4 as above, whose writer cannot keep up, set to wait.
    let path = temp_path("full_ring_wait.mcap");
    let config = LoggerConfig {
        capacity: 4,
        when_full: WhenFull::Wait,
        ..LoggerConfig::new(N)
    };
    let mut logger = McapLogger::create(&path, config).unwrap();
    for k in 0..10_000 {
        assert!(logger.record_with(|s| s.t = k as f64));
    }
    assert_eq!((logger.recorded(), logger.dropped()), (10_000, 0));
    let summary = logger.finish().unwrap();
    assert_eq!(summary.written, 10_000);
    let data = read_log(&path).unwrap();
    let every: Vec<f64> = (0..10_000).map(|k| k as f64).collect();
    assert_numbers(&data, "/state", "t", &every);
    std::fs::remove_file(&path).ok();
}

const CHILD_ENV: &str = "POISE_LOG_TEST_CHILD";

/// Runs one test of this binary in a child process that writes `path`.
fn spawn_child(test: &str, path: &Path) -> std::process::Child {
    Command::new(std::env::current_exe().unwrap())
        .args(["--exact", test, "--nocapture", "--test-threads=1"])
        .env(CHILD_ENV, path)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap()
}

/// A closed loop that never ends by itself: 2 axes, N = 250, a tick per ms.
fn write_until_stopped(path: &Path, stop: Option<&std::sync::atomic::AtomicBool>) {
    let config = LoggerConfig {
        chunk_size: 64 * 1024,
        flush_interval: Duration::from_millis(50),
        ..LoggerConfig::new(N)
    };
    let mut logger = McapLogger::create(path, config).unwrap();
    println!("READY");
    let start = Instant::now();
    let mut k = 0usize;
    while start.elapsed() < Duration::from_secs(60) && !stop.is_some_and(|s| s.load(Ordering::SeqCst)) {
        logger.record_with(|s| {
            s.t = k as f64 * 0.01;
            s.axes[0].x = k as f64;
            s.axes[1].x = -(k as f64);
        });
        k += 1;
        std::thread::sleep(Duration::from_millis(1));
    }
    logger.finish().unwrap();
}

#[test]
fn child_killed_writer() {
    if let Some(path) = std::env::var_os(CHILD_ENV) {
        write_until_stopped(Path::new(&path), None);
    }
}

#[test]
fn child_interrupted_writer() {
    if let Some(path) = std::env::var_os(CHILD_ENV) {
        let flag = install_interrupt_flag().unwrap();
        let again = install_interrupt_flag().unwrap();
        assert!(std::sync::Arc::ptr_eq(&flag, &again), "not idempotent");
        write_until_stopped(Path::new(&path), Some(&flag));
    }
}

fn wait_for_ready(child: &mut std::process::Child) {
    use std::io::BufRead;
    let stdout = child.stdout.take().unwrap();
    let mut lines = std::io::BufReader::new(stdout).lines();
    let ready = lines
        .by_ref()
        .map_while(Result::ok)
        .any(|line| line.trim_end().ends_with("READY"));
    assert!(ready, "child never became ready");
    // Keep reading so the child's later output never meets a closed pipe.
    std::thread::spawn(move || lines.for_each(drop));
}

fn wait_for_size(path: &Path, bytes: u64) {
    let start = Instant::now();
    while std::fs::metadata(path).map(|m| m.len()).unwrap_or(0) < bytes {
        assert!(start.elapsed() < Duration::from_secs(30), "child wrote too little");
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn assert_consecutive_ticks(data: &LogData) -> usize {
    let rows = data.channel("/state").map_or(0, |c| c.rows);
    for group in GROUPS {
        let channel = data.channel(group.topic()).unwrap();
        assert_eq!(channel.rows, rows, "{} rows", group.topic());
        let want: Vec<f64> = (0..rows).map(|k| k as f64 * 0.01).collect();
        assert_numbers(data, group.topic(), "t", &want);
    }
    let want: Vec<f64> = (0..rows).map(|k| k as f64).collect();
    assert_numbers(data, "/state", "x.x", &want);
    rows
}

#[test]
fn killed_writer_leaves_readable_chunks() {
    let path = temp_path("killed.mcap");
    std::fs::remove_file(&path).ok();
    let mut child = spawn_child("child_killed_writer", &path);
    wait_for_ready(&mut child);
    // Several 64 KiB chunks (compressed) are on disk by then.
    wait_for_size(&path, 64 * 1024);
    child.kill().unwrap(); // SIGKILL: no destructor, no finish.
    child.wait().unwrap();
    let data = read_log(&path).unwrap();
    assert!(data.truncated.is_some(), "a killed file cannot be complete");
    let rows = assert_consecutive_ticks(&data);
    assert!(rows >= 50, "only {rows} ticks read back");
    eprintln!("killed file: {rows} ticks read, ended by {:?}", data.truncated);
    std::fs::remove_file(&path).ok();
}

#[test]
fn interrupt_flag_finalises_the_file() {
    let path = temp_path("interrupted.mcap");
    std::fs::remove_file(&path).ok();
    let mut child = spawn_child("child_interrupted_writer", &path);
    wait_for_ready(&mut child);
    wait_for_size(&path, 16 * 1024);
    let pid = child.id().to_string();
    let sent = Command::new("kill").args(["-INT", &pid]).status().unwrap();
    assert!(sent.success());
    let status = child.wait().unwrap();
    assert!(status.success(), "child ended with {status}");
    let data = read_log(&path).unwrap();
    assert_eq!(data.truncated, None, "Ctrl-C must leave a finalised file");
    assert!(assert_consecutive_ticks(&data) > 0);
    std::fs::remove_file(&path).ok();
}
