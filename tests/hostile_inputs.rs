//! Issue 21's hostile inputs at the command line: every one is refused with a
//! clear error and a non-zero exit status before anything is built from it, never
//! a panic, an abort or a hang (each run under a timeout), and an output path that
//! cannot be written is found before the run.

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Runs `poise args` with a deadline; its exit code and stderr.
fn run(args: &[&str], deadline: Duration) -> (Option<i32>, String) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_poise"))
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("binary runs");
    let started = Instant::now();
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            let mut err = String::new();
            std::io::Read::read_to_string(child.stderr.as_mut().unwrap(), &mut err).unwrap();
            return (status.code(), err);
        }
        if started.elapsed() > deadline {
            let _ = child.kill();
            let _ = child.wait();
            panic!("poise {args:?} still running after {deadline:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn refused(args: &[&str], code: i32, says: &str) {
    let (status, err) = run(args, Duration::from_secs(20));
    assert_eq!(status, Some(code), "poise {args:?}: {err}");
    assert!(err.starts_with("error: "), "poise {args:?}: {err}");
    assert!(
        !err.contains("panicked") && !err.contains("memory allocation"),
        "poise {args:?}: {err}"
    );
    assert!(err.contains(says), "poise {args:?}: expected `{says}` in {err}");
}

/// Non-finite and out-of-range numbers: a usage error (2) naming the flag.
#[test]
fn non_finite_and_out_of_range_flags_are_usage_errors() {
    for (args, says) in [
        (&["plan", "--duration", "inf"][..], "--duration"),
        (&["plan", "--duration", "nan"], "--duration"),
        (&["plan", "--pd-max=-1"], "--pd-max"),
        (&["sim", "--dt", "1e-300"], "--dt"),
        (&["sim", "--duration=-2"], "--duration"),
        (&["sim", "--drop=-1"], "--drop"),
        (&["sim", "--drop", "1e9"], "--drop"),
        (&["run", "--duration", "nan"], "--duration"),
        (&["run", "--duration=-3"], "--duration"),
        (&["analyze", "--horizons", "1,nan"], "--horizons"),
        (&["analyze", "--dt", "0"], "--dt"),
        (&["analyze", "--zc", "inf"], "--zc"),
        (&["plant", "--connect-timeout", "nan"], "--connect-timeout"),
        (&["plant", "--connect-timeout", "inf"], "--connect-timeout"),
        (&["plant", "--connect-timeout=-1"], "--connect-timeout"),
        (&["plant", "--answer-timeout-ms=-5"], "--answer-timeout-ms"),
        (&["plant", "--pace", "1e300"], "--pace"),
        (&["controller", "--plant-check-ms", "nan"], "--plant-check-ms"),
        (&["controller", "--max-idle", "nan"], "--max-idle"),
        (&["controller", "--max-idle=-1"], "--max-idle"),
    ] {
        refused(args, 2, says);
    }
}

/// Durations and horizons that would not fit in memory: refused (1) before
/// allocating, with the flag to lower.
#[test]
fn runs_too_large_for_memory_are_refused_before_they_allocate() {
    for args in [
        &["run", "--duration", "1e9"][..],
        &["plan", "--duration", "1e9"],
        &["plan", "--duration", "100000"],
        &["sim", "--duration", "1e12"],
        &["analyze", "--horizons", "1000000"],
        &["plant", "--duration", "1e9"],
        &["controller", "--duration", "1e9"],
    ] {
        refused(args, 1, "budget");
    }
    // The walking MPC's horizon has a limit of its own (5,000 steps, 50 s).
    refused(&["walk", "--horizon", "100000000"], 1, "horizon must be in 1..=5000");
}

/// An output that cannot be written fails before the run, not after it.
#[test]
fn unwritable_outputs_fail_before_the_run() {
    let started = Instant::now();
    refused(
        &["walk", "--json", "/nonexistent-dir/walk.json"],
        1,
        "/nonexistent-dir/walk.json",
    );
    refused(
        &["run", "--log", "/nonexistent-dir/run.mcap"],
        1,
        "/nonexistent-dir/run.mcap",
    );
    refused(&["plan", "--csv", "/"], 1, "directory");
    // A figure directory under a regular file cannot be made.
    let file = std::env::temp_dir().join(format!("poise-hostile-{}", std::process::id()));
    std::fs::write(&file, b"").unwrap();
    let under = file.join("figures");
    refused(&["run", "--plot", under.to_str().unwrap()], 1, "cannot create");
    let _ = std::fs::remove_file(&file);
    // A 10 s walk takes seconds; refusing its output takes none of them.
    assert!(started.elapsed() < Duration::from_secs(5), "{:?}", started.elapsed());
}
