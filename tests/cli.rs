//! The `poise` binary end to end: `analyze` and `plan` write valid JSON and SVG.

use std::process::Command;

fn poise(args: &[&str]) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_poise"))
        .args(args)
        .output()
        .expect("binary runs");
    assert!(
        out.status.success(),
        "poise {args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).expect("utf-8 output")
}

/// Runs `poise args` expecting it to fail (exit 1): its stdout, and its stderr
/// (one `error:` line, no panic).
fn poise_fails(args: &[&str]) -> (String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_poise"))
        .args(args)
        .output()
        .expect("binary runs");
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(out.status.code(), Some(1), "poise {args:?}: {err}");
    assert!(err.starts_with("error: ") && !err.contains("panicked"), "{err}");
    (String::from_utf8(out.stdout).expect("utf-8 output"), err)
}

fn temp_dir(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("poise-cli-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The JSON document at `path`.
fn read_json(path: impl AsRef<std::path::Path>) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn assert_svg(path: &std::path::Path) {
    let text = std::fs::read_to_string(path).unwrap();
    assert!(
        text.starts_with("<svg") && text.trim_end().ends_with("</svg>"),
        "{} is no SVG",
        path.display()
    );
    assert!(text.contains("<polyline"), "{} has no data", path.display());
}

#[test]
fn analyze_prints_the_table_and_writes_json_and_svg() {
    let dir = temp_dir("analyze");
    let json = dir.join("study.json");
    let out = poise(&[
        "analyze",
        "--horizons",
        "1.5,2.5",
        "--json",
        json.to_str().unwrap(),
        "--plot",
        dir.to_str().unwrap(),
    ]);
    for row in [
        "A-CP", "B-CP", "C-CP", "C-COP", "D'-CP", "D'-COP", "D-CP", "D-COP", "E-CP", "E-COP",
    ] {
        assert!(out.lines().any(|l| l.starts_with(row)), "row {row} missing:\n{out}");
    }
    let doc = read_json(&json);
    let rows = doc["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 20);
    let d = rows
        .iter()
        .find(|r| r["formulation"] == "D" && r["output"] == "cop" && r["n"] == 250)
        .unwrap();
    assert!(d["cn"].as_f64().unwrap() > 1.0 && d["past_inv_eps"] == false && d["horizon_s"] == 2.5);
    assert_eq!(doc["params"]["zc"], 1.05);
    assert_svg(&dir.join("fig4_condition_number.svg"));
    assert_svg(&dir.join("fig5_bt_last_row.svg"));
}

#[test]
fn plan_reports_and_writes_csv_json_svg() {
    let dir = temp_dir("plan");
    let csv = dir.join("plan.csv");
    let json = dir.join("plan.json");
    let out = poise(&[
        "plan",
        "--duration",
        "5",
        "--formulation",
        "E",
        "--pd-max",
        "0.8",
        "--csv",
        csv.to_str().unwrap(),
        "--json",
        json.to_str().unwrap(),
        "--plot",
        dir.to_str().unwrap(),
    ]);
    assert!(out.contains("Solved"), "{out}");
    let lines = std::fs::read_to_string(&csv).unwrap().lines().count();
    assert_eq!(lines, 502, "header + N + 1 rows");
    let doc = read_json(&json);
    assert_eq!(doc.as_array().unwrap().len(), 2, "E beside D");
    assert_svg(&dir.join("plan.svg"));
}

#[test]
fn bad_arguments_fail_with_a_message() {
    let out = Command::new(env!("CARGO_BIN_EXE_poise"))
        .args(["plan", "--formulation", "Z"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("unknown formulation"));
    let out = Command::new(env!("CARGO_BIN_EXE_poise"))
        .args(["analyze", "--dt=-1"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("dt"));
}

#[test]
fn run_prints_a_summary_and_writes_json_and_svg() {
    let dir = temp_dir("run");
    let json = dir.join("run.json");
    let out = poise(&[
        "run",
        "--scenario",
        "walk-10s",
        "--formulation",
        "D",
        "--objective",
        "cop",
        "--push",
        "imp:2.6:0.05:1.0",
        "--json",
        json.to_str().unwrap(),
        "--plot",
        dir.to_str().unwrap(),
    ]);
    assert!(out.contains("survived 10.00 s"), "{out}");
    assert!(out.contains("max SP margin used") && out.contains("p99"), "{out}");
    let doc = read_json(&json);
    assert_eq!(doc["outcome"]["outcome"], "survived");
    assert_eq!(doc["axes"][0]["x"].as_array().unwrap().len(), 1000);
    assert_svg(&dir.join("run.svg"));

    // A failed run is reported, and exits 1.
    let (failed, err) = poise_fails(&["run", "--formulation", "E", "--push", "imp:2.4:0.05:2.0"]);
    assert!(failed.contains("FAILED at t = 2.4"), "{failed}");
    assert!(err.contains("the run failed at t = 2.400 s"), "{err}");
    // Bad flags are one clear error, not a panic.
    let out = Command::new(env!("CARGO_BIN_EXE_poise"))
        .args(["run", "--push", "kick:3"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.starts_with("error:") && err.contains("kick:3") && !err.contains("panicked"),
        "{err}"
    );
}

#[test]
fn bench_disturbance_writes_the_table_json() {
    let dir = temp_dir("bench");
    let json = dir.join("table.json");
    let out = poise(&[
        "bench-disturbance",
        "--qp",
        "sparse",
        "--formulations",
        "D,E",
        "--objectives",
        "cop",
        "--pushes",
        "const",
        "--quiet",
        "--json",
        json.to_str().unwrap(),
    ]);
    assert!(out.contains("D COP") && out.contains("E COP"), "{out}");
    let doc = read_json(&json);
    assert_eq!(doc["params"]["n"], 250);
    let cells = doc["cells"].as_array().unwrap();
    assert_eq!(cells.len(), 2);
    // The committed Table III (results/table3_hard_sparse.json) has the same cells.
    let committed = read_json(concat!(env!("CARGO_MANIFEST_DIR"), "/results/table3_hard_sparse.json"));
    for c in cells {
        assert_eq!(c["disturbance"], "const");
        assert!(c["fail_reason"].is_string() && c["saturated_ticks"].is_u64());
        let same = committed["cells"]
            .as_array()
            .unwrap()
            .iter()
            .find(|r| r["formulation"] == c["formulation"] && r["objective"] == "cop" && r["disturbance"] == "const")
            .unwrap();
        assert_eq!(c["max_accel"], same["max_accel"], "{} COP const", c["formulation"]);
    }
    // D COP survives the most constant push, 7.9x E COP (1.03 against 0.13 m/s²).
    let best: Vec<_> = cells.iter().filter(|c| c["ratio"] == 1.0).collect();
    assert_eq!(best.len(), 1, "exactly one row is the column's best");
    assert_eq!(best[0]["formulation"], "D");
}

/// `--stepping` adds pinned and adaptive rows for the formulations that have them (not
/// E clip), each group ranked on its own.
#[test]
fn bench_disturbance_with_stepping_adds_its_rows() {
    let dir = temp_dir("bench-stepping");
    let json = dir.join("table.json");
    let out = poise(&[
        "bench-disturbance",
        "--qp",
        "sparse",
        "--formulations",
        "D,Eclip",
        "--objectives",
        "cop",
        "--pushes",
        "const",
        "--stepping",
        "--quiet",
        "--json",
        json.to_str().unwrap(),
    ]);
    for row in ["D COP ", "D COP pinned", "D COP step", "E clip COP"] {
        assert!(out.contains(row), "no `{row}` row: {out}");
    }
    assert!(!out.contains("E clip COP step"), "{out}");
    let doc = read_json(&json);
    let cells = doc["cells"].as_array().unwrap();
    let groups: Vec<&str> = cells.iter().map(|c| c["footsteps"].as_str().unwrap()).collect();
    assert_eq!(groups, ["fixed", "fixed", "pinned", "adaptive"]);
    // Each group's best is 1: the lone pinned and adaptive rows are their own best.
    assert_eq!(cells[2]["ratio"], 1.0);
    assert_eq!(cells[3]["ratio"], 1.0);
    let err = Command::new(env!("CARGO_BIN_EXE_poise"))
        .args(["bench-disturbance", "--stepping", "--step-weight", "nan"])
        .output()
        .unwrap();
    assert!(!err.status.success());
    let text = String::from_utf8_lossy(&err.stderr);
    assert!(text.contains("--step-weight") && !text.contains("panicked"), "{text}");
}

#[test]
fn no_arguments_runs_the_main_job() {
    let dir = temp_dir("main-job");
    let out = Command::new(env!("CARGO_BIN_EXE_poise"))
        .current_dir(&dir)
        .output()
        .expect("binary runs");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("walk-10s | D tracking the COP") && text.contains("survived"),
        "{text}"
    );
    assert_svg(&dir.join("poise-run").join("run.svg"));
}

#[test]
fn a_closed_pipe_ends_the_output_quietly() {
    use std::io::Read;
    use std::process::Stdio;
    let mut child = Command::new(env!("CARGO_BIN_EXE_poise"))
        .args(["analyze", "--horizons", "1.5,2.5,3.5,4.5,5.5"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("binary runs");
    // Read one byte, then close the pipe while poise still has lines to print.
    let mut stdout = child.stdout.take().unwrap();
    let mut first = [0u8; 1];
    stdout.read_exact(&mut first).unwrap();
    drop(stdout);
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        !stderr.contains("panicked"),
        "poise panicked on a closed pipe: {stderr}"
    );
    assert_ne!(out.status.code(), Some(101), "exit code of a Rust panic");
}

#[test]
fn sim_drops_g1_and_solo12_and_they_settle_on_every_terrain() {
    let dir = temp_dir("sim");
    for (robot, terrain) in [("g1", "flat"), ("solo12", "flat"), ("g1", "pitch5"), ("g1", "roll10")] {
        let out = poise(&[
            "sim",
            "--robot",
            robot,
            "--terrain",
            terrain,
            "--duration",
            "2",
            "--plot",
            dir.to_str().unwrap(),
        ]);
        assert!(out.contains("no non-foot contact"), "{robot} fell on {terrain}:\n{out}");
        // "contact force 100.0% of weight": the settled feet carry the weight.
        let pct: f64 = out
            .split("contact force ")
            .nth(1)
            .and_then(|s| s.split('%').next())
            .and_then(|s| s.parse().ok())
            .unwrap_or_else(|| panic!("no contact force line:\n{out}"));
        assert!(
            (pct - 100.0).abs() < 2.0,
            "{robot} {terrain}: contact force {pct}% of weight"
        );
        assert!(out.contains("real-time factor"), "{out}");
        assert_svg(&dir.join("sim.svg"));
    }
    let bad = Command::new(env!("CARGO_BIN_EXE_poise"))
        .args(["sim", "--robot", "atlas"])
        .output()
        .unwrap();
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("unknown robot"));
}

#[test]
fn sim_log_holds_the_robot_for_foxglove() {
    let dir = temp_dir("sim-log");
    let path = dir.join("g1.mcap");
    let out = poise(&[
        "sim",
        "--duration",
        "0.2",
        "--log",
        path.to_str().unwrap(),
        "--log-every",
        "20",
    ]);
    assert!(out.contains("0 dropped"), "{out}");
    let bytes = std::fs::read(&path).unwrap();
    let mut counts = std::collections::BTreeMap::new();
    for message in mcap::MessageStream::new(&bytes).unwrap() {
        let message = message.unwrap();
        *counts.entry(message.channel.topic.clone()).or_insert(0) += 1;
    }
    // 400 steps of 0.5 ms, every 20th logged.
    assert_eq!(counts.get("/robot_description"), Some(&1));
    for topic in ["/tf", "/joint_states", "/contacts", "/contact_forces"] {
        assert_eq!(counts.get(topic), Some(&20), "{topic}: {counts:?}");
    }
}

#[test]
fn a_100_s_run_log_under_a_cpu_hog_loses_no_tick() {
    // Two busy threads (this machine's cores) for as long as the run takes.
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let hogs: Vec<_> = (0..2)
        .map(|_| {
            let stop = stop.clone();
            std::thread::spawn(move || {
                let mut x = 0u64;
                while !stop.load(std::sync::atomic::Ordering::Relaxed) {
                    x = x.wrapping_mul(6364136223846793005).wrapping_add(1);
                }
                x
            })
        })
        .collect();
    let dir = temp_dir("log-hog");
    let path = dir.join("run100.mcap");
    let out = poise(&[
        "run",
        "--duration",
        "100",
        "--log-strict",
        "--log",
        path.to_str().unwrap(),
    ]);
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    for h in hogs {
        h.join().unwrap();
    }
    assert!(out.contains("(10000 ticks, 0 dropped"), "{out}");
    let data = poise::log::read_log(&path).unwrap();
    assert_eq!(data.channel("/state").unwrap().rows, 10_000);
}

#[test]
fn sim_log_format_ros2_writes_a_ros2_bag_that_reads_back() {
    let dir = temp_dir("sim-ros2");
    let path = dir.join("g1_ros2.mcap");
    let args = [
        "sim",
        "--duration",
        "0.2",
        "--log-every",
        "20",
        "--log-format",
        "ros2",
        "--log",
    ];
    let out = poise(&[&args[..], &[path.to_str().unwrap()]].concat());
    assert!(out.contains("0 dropped"), "{out}");
    let bytes = std::fs::read(&path).unwrap();
    let mut counts = std::collections::BTreeMap::new();
    for message in mcap::MessageStream::new(&bytes).unwrap() {
        let message = message.unwrap();
        assert_eq!(message.channel.message_encoding, "cdr");
        let schema = message.channel.schema.as_ref().unwrap();
        assert_eq!(schema.encoding, "ros2msg");
        *counts
            .entry((message.channel.topic.clone(), schema.name.clone()))
            .or_insert(0) += 1;
    }
    for (topic, ty) in [
        ("/tf", "tf2_msgs/msg/TFMessage"),
        ("/joint_states", "sensor_msgs/msg/JointState"),
        ("/contacts", "visualization_msgs/msg/MarkerArray"),
        ("/wrench/left_ankle_roll_link", "geometry_msgs/msg/WrenchStamped"),
        ("/com", "geometry_msgs/msg/PointStamped"),
    ] {
        assert_eq!(counts.get(&(topic.into(), ty.into())), Some(&20), "{topic}: {counts:?}");
    }
    // poise's reader decodes it by its schemas.
    let data = poise::log::read_log(&path).unwrap();
    assert!(data.skipped.is_empty(), "{:?}", data.skipped);
    let names = data.channel("/joint_states").unwrap().columns["name"]
        .text_row(0)
        .unwrap();
    assert_eq!(names.len(), 29);
    let bad = Command::new(env!("CARGO_BIN_EXE_poise"))
        .args(["sim", "--log-format", "bag"])
        .output()
        .unwrap();
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("[possible values: foxglove, ros2]"));
}

#[test]
fn walk_pushes_g1_standing_and_writes_json_svg_and_mcap() {
    let dir = temp_dir("walk");
    let (json, mcap) = (dir.join("walk.json"), dir.join("walk.mcap"));
    let out = poise(&[
        "walk",
        "--scenario",
        "g1-stand",
        "--push",
        "120N:1.0:0.05:x",
        "--json",
        json.to_str().unwrap(),
        "--plot",
        dir.to_str().unwrap(),
        "--log",
        mcap.to_str().unwrap(),
    ]);
    assert!(out.contains("SURVIVED"), "{out}");
    assert!(out.contains("tick times") && out.contains("real time"), "{out}");
    let v = read_json(&json);
    assert_eq!(v["outcome"]["outcome"], "survived");
    assert_eq!(v["config"]["scenario"]["name"], "g1-stand");
    assert!(v["trace"]["t"].as_array().unwrap().len() > 390);
    assert_svg(&dir.join("walk.svg"));
    assert!(std::fs::metadata(&mcap).unwrap().len() > 100_000);
    // A fall is reported with its reason, and exits 1.
    let (out, err) = poise_fails(&["walk", "--scenario", "g1-stand", "--push", "400N:1.0:0.1:x"]);
    assert!(out.contains("FAILED at t = "), "{out}");
    assert!(err.contains("the walk failed at t = "), "{err}");
    // From the sensors through the state estimator: said in the header, G1 stands,
    // and the log has the estimate beside the truth at every record.
    let estimated = dir.join("estimated.mcap");
    let out = poise(&[
        "walk",
        "--scenario",
        "g1-stand",
        "--state",
        "estimated",
        "--sensors",
        "realistic",
        "--log",
        estimated.to_str().unwrap(),
        "--log-every",
        "40",
    ]);
    assert!(out.contains("from realistic sensors (estimated state)"), "{out}");
    assert!(out.contains("SURVIVED"), "{out}");
    let bytes = std::fs::read(&estimated).unwrap();
    let (mut records, mut estimates) = (0, 0);
    for message in mcap::MessageStream::new(&bytes).unwrap() {
        let message = message.unwrap();
        match message.channel.topic.as_str() {
            "/contact_forces" => records += 1,
            "/estimate" => {
                estimates += 1;
                let m: serde_json::Value = serde_json::from_slice(&message.data).unwrap();
                let (e, t) = (&m["estimated"]["com"], &m["truth"]["com"]);
                let error = e[0].as_f64().unwrap() - t[0].as_f64().unwrap();
                assert!((m["error"]["com"][0].as_f64().unwrap() - error).abs() < 1e-12, "{m}");
                assert!(
                    error.abs() < 0.02,
                    "standing, the COM estimate is off by {error} m: {m}"
                );
            }
            _ => {}
        }
    }
    assert!(
        records > 50 && estimates == records,
        "{records} records, {estimates} estimates"
    );
}

/// `--stepping on`: the standing robot has no footstep to move and stands as without;
/// the JSON trace carries the footstep offsets (none without the flag).
#[test]
fn walk_with_stepping_traces_the_footstep_offsets() {
    let dir = temp_dir("walk-stepping");
    let json = dir.join("walk.json");
    let out = poise(&[
        "walk",
        "--scenario",
        "g1-stand",
        "--stepping",
        "on",
        "--json",
        json.to_str().unwrap(),
    ]);
    assert!(out.contains("SURVIVED"), "{out}");
    let v = read_json(&json);
    let offsets = v["trace"]["footstep_offsets"].as_array().unwrap();
    assert_eq!(offsets.len(), v["trace"]["t"].as_array().unwrap().len());
    assert!(v["config"]["stepping"]["step_weight"].as_f64().unwrap() > 0.0);
}

/// Runs `poise args`, sends it SIGTERM after 1.5 s, and returns its output once it
/// exits: it must exit 0, having said `INTERRUPTED at t = …`; the time it names.
fn terminated(args: &[&str]) -> (std::process::Output, f64) {
    let child = Command::new(env!("CARGO_BIN_EXE_poise"))
        .args(args)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(1500));
    // SAFETY: a signal to our own child, which is still running (not yet waited on).
    assert_eq!(unsafe { libc::kill(child.id() as i32, libc::SIGTERM) }, 0);
    let out = child.wait_with_output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(out.status.success(), "{stdout}{}", String::from_utf8_lossy(&out.stderr));
    let stopped: f64 = stdout
        .split("INTERRUPTED at t = ")
        .nth(1)
        .and_then(|s| s.split(' ').next())
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| panic!("no INTERRUPTED line:\n{stdout}"));
    (out, stopped)
}

/// The messages of a complete MCAP file (every record reads).
fn mcap_messages(path: &std::path::Path) -> usize {
    let bytes = std::fs::read(path).unwrap();
    let mut messages = 0;
    for message in mcap::MessageStream::new(&bytes).unwrap() {
        message.unwrap();
        messages += 1;
    }
    messages
}

/// SIGTERM (as Ctrl-C) ends a walk at the next plant step: it says so, exits 0 as
/// `poise run` does, and writes its JSON and a complete MCAP for the part walked.
#[test]
fn a_terminated_walk_writes_its_outputs() {
    let dir = temp_dir("walk-term");
    let (json, mcap) = (dir.join("walk.json"), dir.join("walk.mcap"));
    // g1-walk is 11.3 s of simulated time; the test build runs it for longer than
    // the 1.5 s before the signal.
    let (_, said) = terminated(&[
        "walk",
        "--json",
        json.to_str().unwrap(),
        "--log",
        mcap.to_str().unwrap(),
    ]);
    let v = read_json(&json);
    assert_eq!(v["outcome"]["outcome"], "interrupted");
    let stopped = v["outcome"]["time"].as_f64().unwrap();
    assert!(stopped > 0.0 && stopped < 11.3, "stopped at {stopped} s");
    assert!((said - stopped).abs() < 0.01, "said {said} s, recorded {stopped} s");
    let messages = mcap_messages(&mcap);
    assert!(messages > 10, "{messages} messages in the MCAP");
}

/// SIGTERM ends a drop test at the next plant step, as it ends a walk: exit 0, and
/// a complete MCAP of the part run.
#[test]
fn a_terminated_sim_writes_its_log() {
    let dir = temp_dir("sim-term");
    let mcap = dir.join("sim.mcap");
    let (_, stopped) = terminated(&["sim", "--duration", "120", "--log", mcap.to_str().unwrap()]);
    assert!(stopped > 0.0 && stopped < 120.0, "stopped at {stopped} s");
    let messages = mcap_messages(&mcap);
    assert!(messages > 10, "{messages} messages in the MCAP");
}

#[test]
fn walk_rejects_bad_arguments() {
    for args in [
        &["walk", "--scenario", "g1-fly"][..],
        &["walk", "--robot", "solo12"],
        &["walk", "--push", "60N:2.6"],
        &["walk", "--formulation", "Z"],
        &["walk", "--mpc-iterations", "0"],
        &["walk", "--mpc-iterations", "all"],
        &["walk", "--state", "guessed"],
        &["walk", "--sensors", "perfect"],
        &["walk", "--stepping", "maybe"],
        &["walk", "--stepping", "on", "--step-weight", "0"],
        &["walk", "--stepping", "on", "--aim-threshold", "nan"],
        &["bench-humanoid", "--stepping", "--step-weight", "-1"],
        &["bench-humanoid", "--phase-sweep", "0"],
        &["plant", "--robot", "g1", "--rt-priority", "0"],
        // The humanoid pair's flags: a robot that does not walk, a LIPM scenario for
        // the robot, a pelvis push in the wrong syntax, humanoid flags without a robot.
        &["plant", "--robot", "solo12"],
        &["plant", "--robot", "g1", "--scenario", "walk-10s"],
        &["plant", "--robot", "g1", "--push", "imp:2.4:0.05:0.5"],
        &["plant", "--robot", "g1", "--duration", "2"],
        &["plant", "--steps", "2"],
        &["controller", "--robot", "solo12"],
    ] {
        let out = Command::new(env!("CARGO_BIN_EXE_poise")).args(args).output().unwrap();
        assert!(!out.status.success(), "poise {args:?} succeeded");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.starts_with("error: ") && !err.contains("panicked"), "{err}");
    }
}

#[test]
fn help_lists_the_closed_choices_and_every_spelling_still_parses() {
    let help = |cmd: &str| poise(&[cmd, "--help"]);
    let plant = help("plant");
    for choice in ["lockstep", "realtime", "wait", "end", "walk-10s-2d"] {
        assert!(
            plant.contains(choice),
            "`poise plant --help` lacks `{choice}`:\n{plant}"
        );
    }
    let run = help("run");
    for choice in [
        "D'",
        "Eclip",
        "cop",
        "com_velocity",
        "hard",
        "soft",
        "condensed",
        "sparse",
        "riccati",
        "dual-active-set",
    ] {
        assert!(run.contains(choice), "`poise run --help` lacks `{choice}`:\n{run}");
    }
    let walk = help("walk");
    for choice in ["g1", "solo12", "g1-walk-pitch5", "E", "clarabel-condensed"] {
        assert!(walk.contains(choice), "`poise walk --help` lacks `{choice}`:\n{walk}");
    }
    assert!(help("sim").contains("roll10"));
    assert!(help("bench-humanoid").contains("walk-y"));
    // The library's spellings (aliases, any case) parse as they always did: a short
    // run with each is no failure of the arguments.
    for formulation in ["d", "DP", "d'", "e-clip", "E clip", "eclip"] {
        let out = Command::new(env!("CARGO_BIN_EXE_poise"))
            .args([
                "run",
                "--formulation",
                formulation,
                "--objective",
                "ZMP",
                "--duration",
                "0.05",
            ])
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "--formulation {formulation}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
}
