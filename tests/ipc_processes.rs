//! Plant and controller as separate processes (DESIGN §8): lockstep
//! traces equal the in-process runner's bit for bit; a controller killed with
//! SIGKILL mid-run is detected within 2 control periods, the fallback applied,
//! a restarted controller resumes; a killed plant leaves the controller idling;
//! stale resources are gone after the next run.
//!
//! Every test has its own namespace (parallel tests never cross), every child is
//! killed by a guard if the test fails, and every wait has a deadline.

use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant, SystemTime};

use poise::ipc::{list_services, Namespace};
use poise::sim::{Disturbance, NoObserver, RunConfig, Scenario};
use serde_json::Value;

const DEADLINE: Duration = Duration::from_secs(240);

/// Each test keeps two or three processes busy on a 2-core machine, and the kill
/// tests bound detection latencies of a few ms: the tests run one at a time, so
/// that no bound is measured on a plant starved by another test's processes.
static ONE_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn one_at_a_time() -> std::sync::MutexGuard<'static, ()> {
    ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner())
}

/// Kills every child still running when dropped (a failed assertion included).
/// Each child keeps the path of its log, for the failure messages.
struct Children(Vec<Child>, Vec<PathBuf>);

impl Children {
    fn new() -> Self {
        Children(Vec::new(), Vec::new())
    }

    fn spawn(&mut self, args: &[&str], out: &std::path::Path) -> usize {
        self.1.push(out.to_path_buf());
        let log = std::fs::File::create(out).unwrap();
        let child = Command::new(env!("CARGO_BIN_EXE_poise"))
            .args(args)
            .stdout(log.try_clone().unwrap())
            .stderr(log)
            .stdin(Stdio::null())
            .spawn()
            .unwrap();
        self.0.push(child);
        self.0.len() - 1
    }

    /// Waits for child `i` to exit, or fails the test at the deadline.
    fn wait(&mut self, i: usize, what: &str) -> std::process::ExitStatus {
        let start = Instant::now();
        loop {
            if let Some(status) = self.0[i].try_wait().unwrap() {
                return status;
            }
            assert!(start.elapsed() < DEADLINE, "{what} did not exit within {DEADLINE:?}");
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// A plant on namespace `ns` with the further flags `args`, writing its JSON
    /// document to `json`.
    fn plant(&mut self, ns: &str, args: &[&str], json: &std::path::Path, out: &std::path::Path) -> usize {
        let json = json.to_str().unwrap();
        let args: Vec<&str> = ["plant", "--namespace", ns]
            .iter()
            .chain(args)
            .chain(&["--json", json])
            .copied()
            .collect();
        self.spawn(&args, out)
    }

    /// A controller on namespace `ns` that idles out after 60 s without a plant.
    fn controller(&mut self, ns: &str, out: &std::path::Path) -> usize {
        self.spawn(&["controller", "--namespace", ns, "--max-idle", "60"], out)
    }

    /// G1's walking controller on namespace `ns`, idling out as [`Children::controller`].
    fn humanoid_controller(&mut self, ns: &str, out: &std::path::Path) -> usize {
        self.spawn(
            &["controller", "--robot", "g1", "--namespace", ns, "--max-idle", "60"],
            out,
        )
    }

    /// Waits for child `i` and fails the test, with its log, unless it exited 0.
    fn succeeds(&mut self, i: usize, what: &str) {
        let status = self.wait(i, what);
        assert!(status.success(), "{what} failed: {}", log_of(&self.1[i]));
    }

    /// SIGKILLs child `i` and reaps it.
    fn kill(&mut self, i: usize) {
        self.0[i].kill().unwrap();
        self.0[i].wait().unwrap();
    }
}

impl Drop for Children {
    fn drop(&mut self) {
        for c in &mut self.0 {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

fn namespace(name: &str) -> String {
    format!("it-{}-{name}", std::process::id())
}

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("poise-ipc-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn read_json(path: &std::path::Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn floats(v: &Value) -> Vec<u64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap().to_bits())
        .collect()
}

fn log_of(path: &std::path::Path) -> String {
    std::fs::read_to_string(path).unwrap_or_default()
}

const PUSH: &str = "imp:2.4:0.05:0.8";

#[test]
fn lockstep_traces_equal_the_in_process_runner_bit_for_bit() {
    let _one_at_a_time = one_at_a_time();
    let ns = namespace("lockstep");
    let d = dir("lockstep");
    let json = d.join("plant.json");
    let mcap = d.join("plant.mcap");
    let mut kids = Children::new();
    // The controller first: either may start first.
    let c = kids.controller(&ns, &d.join("controller.log"));
    let p = kids.plant(
        &ns,
        &["--push", PUSH, "--log", mcap.to_str().unwrap()],
        &json,
        &d.join("plant.log"),
    );
    kids.succeeds(p, "plant");
    kids.succeeds(c, "controller");

    let push: Disturbance = PUSH.parse().unwrap();
    let reference = poise::sim::run(
        &Scenario::walk_10s(),
        &[push],
        &RunConfig::default(),
        &mut NoObserver,
        None,
    )
    .unwrap();
    let plant = read_json(&json);
    assert_eq!(plant["outcome"], "survived");
    assert!(reference.survived());
    assert_eq!(plant["summary"]["faults"].as_array().unwrap().len(), 0);
    let t: Vec<u64> = reference.t.iter().map(|x| x.to_bits()).collect();
    assert_eq!(floats(&plant["t"]), t);
    let (ours, theirs) = (&plant["axes"][0], &reference.axes[0]);
    for (name, want) in [
        ("x", &theirs.x),
        ("xd", &theirs.xd),
        ("xdd", &theirs.xdd),
        ("p", &theirs.p),
        ("cop_rate_cmd", &theirs.cop_rate_cmd),
        ("cop_rate_applied", &theirs.cop_rate_applied),
        ("next_cop", &theirs.next_cop),
    ] {
        let want: Vec<u64> = want.iter().map(|x| x.to_bits()).collect();
        assert_eq!(
            floats(&ours[name]),
            want,
            "trace `{name}` differs from the in-process runner"
        );
    }
    // The plant's MCAP log has every tick, through the run logger's channels.
    let log = poise::log::read_log(&mcap).unwrap();
    assert_eq!(log.channel("/state").map(|c| c.rows), Some(1000));
    // The push is in the plant's trace: the measured acceleration jumps by 0.8 m/s² at 2.4 s.
    let xdd = |k: usize| ours["xdd"][k].as_f64().unwrap();
    assert!(xdd(240) - xdd(239) > 0.5, "no push seen at t = 2.4 s");
    assert!(list_services(&Namespace::new(&ns).unwrap()).unwrap().is_empty());
    let _ = std::fs::remove_dir_all(&d);
}

/// Blocks until the plant has published a state of tick `k` or later (the plant
/// must be paced, or the run may be over before the watcher subscribes).
fn wait_for_tick(ns: &str, k: u64) {
    let services =
        poise::ipc::service::open_services(&Namespace::new(ns).unwrap(), "watcher", Duration::from_secs(5)).unwrap();
    let sub = services.state.subscriber_builder().create().unwrap();
    let start = Instant::now();
    loop {
        while let Some(s) = sub.receive().unwrap() {
            if s.tick >= k {
                return;
            }
        }
        assert!(start.elapsed() < DEADLINE, "the plant never reached tick {k}");
        std::thread::sleep(Duration::from_micros(200));
    }
}

fn unix_ns() -> u128 {
    SystemTime::now()
        .duration_since(SystemTime::UNIX_EPOCH)
        .unwrap()
        .as_nanos()
}

#[test]
fn a_killed_controller_is_detected_the_fallback_applied_and_a_new_one_resumes() {
    let _one_at_a_time = one_at_a_time();
    let ns = namespace("fault");
    let d = dir("fault");
    let json = d.join("plant.json");
    let mut kids = Children::new();
    // Paced at half real time, so that the watcher sees tick 300 go by.
    let p = kids.plant(&ns, &["--push", PUSH, "--pace", "0.5"], &json, &d.join("plant.log"));
    let c1 = kids.controller(&ns, &d.join("controller1.log"));
    wait_for_tick(&ns, 300);
    let killed_at = unix_ns();
    kids.kill(c1); // SIGKILL
    std::thread::sleep(Duration::from_millis(300));
    let c2 = kids.controller(&ns, &d.join("controller2.log"));
    kids.succeeds(p, "plant");
    kids.succeeds(c2, "controller");

    let plant = read_json(&json);
    let faults = plant["summary"]["faults"].as_array().unwrap();
    assert_eq!(faults.len(), 1, "{faults:?}");
    let f = &faults[0];
    assert_eq!(f["kind"], "controller_dead");
    assert_eq!(f["fallback"], "cop_rate_zero");
    let tick = f["tick"].as_u64().unwrap() as usize;
    assert!((300..400).contains(&tick), "fault at tick {tick}");
    // Detected after the kill, at the first state it left unanswered: every tick before
    // the fault's was the controller's. How soon in wall-clock time is a latency,
    // measured by `./scripts/kill_latency.sh` (BENCHMARKS.md), only printed here.
    let detected = f["detected_unix_ns"].as_u64().unwrap() as u128;
    let latency_ms = (detected.saturating_sub(killed_at)) as f64 / 1e6;
    eprintln!("controller loss detected {latency_ms:.2} ms after the SIGKILL");
    assert!(detected >= killed_at, "detected before the kill");
    let sources = plant["axes"][0]["source"].as_array().unwrap();
    assert!(
        sources[..tick].iter().all(|s| s != "hold"),
        "a tick before the fault held"
    );
    // The fallback: zero COP rate applied at the fault tick, shown as a hold.
    let axis = &plant["axes"][0];
    assert_eq!(axis["cop_rate_applied"][tick].as_f64(), Some(0.0));
    assert_eq!(axis["source"][tick], "hold");
    // The restarted controller resumed: it answered, and the run went to the end.
    assert!(f["reconnected_after_ms"].as_f64().unwrap() >= 250.0);
    assert_eq!(plant["t"].as_array().unwrap().len(), 1000);
    assert_eq!(plant["outcome"], "survived");
    assert_ne!(axis["source"][tick + 1], "hold");
    assert!(log_of(&d.join("controller2.log")).contains("ticks answered"));

    // A further start runs cleanly and leaves nothing behind.
    let json2 = d.join("plant2.json");
    let p = kids.plant(&ns, &["--duration", "1"], &json2, &d.join("plant2.log"));
    let c = kids.spawn(
        &["controller", "--namespace", &ns, "--duration", "1", "--max-idle", "60"],
        &d.join("controller3.log"),
    );
    kids.succeeds(p, "plant");
    kids.succeeds(c, "controller");
    assert_eq!(read_json(&json2)["summary"]["faults"].as_array().unwrap().len(), 0);
    assert_eq!(
        list_services(&Namespace::new(&ns).unwrap()).unwrap(),
        Vec::<String>::new()
    );
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_killed_plant_leaves_the_controller_idle_and_stale_memory_is_cleaned_on_the_next_start() {
    let _one_at_a_time = one_at_a_time();
    let ns = namespace("plantkill");
    let d = dir("plantkill");
    let mut kids = Children::new();
    let c = kids.spawn(
        &[
            "controller",
            "--namespace",
            &ns,
            "--plant-check-ms",
            "20",
            "--max-idle",
            "60",
        ],
        &d.join("controller.log"),
    );
    let p = kids.spawn(&["plant", "--namespace", &ns, "--pace", "0.5"], &d.join("plant.log"));
    wait_for_tick(&ns, 100);
    kids.kill(p);
    // The controller notices and idles (blocking waits: it uses little CPU).
    let start = Instant::now();
    while !log_of(&d.join("controller.log")).contains("plant dead") {
        assert!(
            start.elapsed() < Duration::from_secs(30),
            "{}",
            log_of(&d.join("controller.log"))
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    let cpu = |pid: u32| -> u64 {
        let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).unwrap();
        let fields: Vec<&str> = stat.rsplit(')').next().unwrap().split_whitespace().collect();
        fields[11].parse::<u64>().unwrap() + fields[12].parse::<u64>().unwrap()
    };
    let pid = kids.0[c].id();
    let before = cpu(pid);
    std::thread::sleep(Duration::from_secs(1));
    let ticks = cpu(pid) - before; // clock ticks (1/100 s) of CPU in 1 s
                                   // A CPU share is a measurement, not a behaviour: printed, not asserted.
    eprintln!("the idle controller used {ticks}% of a core");
    kids.kill(c);
    // Both killed: their services are stale now.
    let ns_ = Namespace::new(&ns).unwrap();
    assert!(!list_services(&ns_).unwrap().is_empty());

    // The next start removes the stale resources, runs, and leaves nothing.
    let p = kids.spawn(
        &["plant", "--namespace", &ns, "--duration", "0.5"],
        &d.join("plant2.log"),
    );
    let c = kids.controller(&ns, &d.join("controller2.log"));
    kids.succeeds(p, "plant");
    kids.succeeds(c, "controller");
    // Which process removed the stale resources is not asserted: any iceoryx2
    // node that starts on the machine (another test's, too) cleans every dead node.
    assert_eq!(list_services(&ns_).unwrap(), Vec::<String>::new());
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn realtime_mode_steps_on_the_wall_clock() {
    let _one_at_a_time = one_at_a_time();
    let ns = namespace("realtime");
    let d = dir("realtime");
    let json = d.join("plant.json");
    let mut kids = Children::new();
    let p = kids.plant(
        &ns,
        &["--mode", "realtime", "--duration", "1"],
        &json,
        &d.join("plant.log"),
    );
    let c = kids.controller(&ns, &d.join("controller.log"));
    let start = Instant::now();
    kids.succeeds(p, "plant");
    let wall = start.elapsed();
    kids.succeeds(c, "controller");
    // 1 s of simulated time takes at least 1 s of wall time (1000 slots of 1 ms).
    assert!(wall >= Duration::from_millis(1000), "1 s of real time took {wall:?}");
    let plant = read_json(&json);
    assert_eq!(plant["outcome"], "survived", "{}", log_of(&d.join("plant.log")));
    assert_eq!(plant["t"].as_array().unwrap().len(), 100);
    assert_eq!(plant["summary"]["mode"], "realtime");
    assert!(plant["summary"]["round_trip_us"]["median"].as_f64().unwrap() > 0.0);
    let _ = std::fs::remove_dir_all(&d);
}

/// Issue 21's real-time kill test: the controller of a real-time plant is SIGKILLed
/// mid-walk, the plant balances the LIPM by itself (the last plan continued, then the
/// capture-point law) for 10 s of wall-clock time while it walks on, and a restarted
/// controller takes the robot back; the run survives to its end and exits 0.
#[test]
fn a_realtime_plant_keeps_the_robot_up_for_ten_seconds_without_its_controller() {
    let _one_at_a_time = one_at_a_time();
    let ns = namespace("rt-loss");
    let d = dir("rt-loss");
    let json = d.join("plant.json");
    let mut kids = Children::new();
    let p = kids.plant(
        &ns,
        &["--mode", "realtime", "--duration", "15", "--connect-timeout", "30"],
        &json,
        &d.join("plant.log"),
    );
    let c1 = kids.controller(&ns, &d.join("controller1.log"));
    wait_for_tick(&ns, 150);
    kids.kill(c1);
    std::thread::sleep(Duration::from_secs(10));
    let c2 = kids.controller(&ns, &d.join("controller2.log"));
    kids.succeeds(p, "plant");
    kids.succeeds(c2, "controller");
    let plant = read_json(&json);
    assert_eq!(plant["outcome"], "survived", "{}", log_of(&d.join("plant.log")));
    assert_eq!(plant["t"].as_array().unwrap().len(), 1500);
    let faults = plant["summary"]["faults"].as_array().unwrap();
    assert_eq!(faults.len(), 1, "{faults:?}");
    let f = &faults[0];
    assert_eq!(f["kind"], "controller_dead");
    assert_eq!(f["fallback"], "plan_then_capture_point");
    let reconnected = f["reconnected_after_ms"]
        .as_f64()
        .expect("the restarted controller answered");
    assert!(reconnected >= 10_000.0, "reconnected after {reconnected} ms");
    // While alone the plant moved the COP itself (a zero rate would have let the
    // robot fall within half a second), and the restarted controller's answers came
    // from its solver again.
    let tick = f["tick"].as_u64().unwrap() as usize;
    let axis = &plant["axes"][0];
    let applied = axis["cop_rate_applied"].as_array().unwrap();
    let moving = applied[tick + 1..tick + 900]
        .iter()
        .filter(|r| r.as_f64().unwrap().abs() > 1e-6)
        .count();
    assert!(moving > 300, "the fallback moved the COP in only {moving} of 900 ticks");
    let sources = axis["source"].as_array().unwrap();
    assert!(
        sources[1400..].iter().all(|s| s != "hold"),
        "the new controller did not take over"
    );
    let _ = std::fs::remove_dir_all(&d);
}

/// Two plants in one namespace would read each other's commands and both 'survive':
/// the second is refused at once, with a message, and exits non-zero; the first runs on.
#[test]
fn a_second_plant_in_a_namespace_is_refused() {
    let _one_at_a_time = one_at_a_time();
    let ns = namespace("two-plants");
    let d = dir("two-plants");
    let mut kids = Children::new();
    let first = kids.plant(&ns, &["--duration", "1"], &d.join("p1.json"), &d.join("p1.log"));
    std::thread::sleep(Duration::from_millis(500));
    let second = kids.plant(&ns, &["--duration", "1"], &d.join("p2.json"), &d.join("p2.log"));
    let status = kids.wait(second, "second plant");
    assert!(!status.success(), "a second plant of the namespace exited 0");
    let log = log_of(&d.join("p2.log"));
    assert!(log.contains("already has a live plant"), "{log}");
    let c = kids.controller(&ns, &d.join("controller.log"));
    kids.succeeds(first, "first plant");
    kids.succeeds(c, "controller");
    assert_eq!(read_json(&d.join("p1.json"))["outcome"], "survived");
    let _ = std::fs::remove_dir_all(&d);
}

/// A second controller of a namespace whose controller lives is refused with a message
/// and exits non-zero, without touching the run; the first answers to the end and
/// exits 0 on the plant's END, as does the plant.
#[test]
fn a_second_controller_in_a_namespace_is_refused_and_the_first_exits_on_end() {
    let _one_at_a_time = one_at_a_time();
    let ns = namespace("two-controllers");
    let d = dir("two-controllers");
    let json = d.join("plant.json");
    let mut kids = Children::new();
    let p = kids.plant(&ns, &["--pace", "0.5", "--duration", "3"], &json, &d.join("plant.log"));
    let first = kids.controller(&ns, &d.join("controller1.log"));
    wait_for_tick(&ns, 20);
    let second = kids.controller(&ns, &d.join("controller2.log"));
    let status = kids.wait(second, "second controller");
    assert!(!status.success(), "a second controller of the namespace exited 0");
    let log = log_of(&d.join("controller2.log"));
    assert!(log.contains("already has a live controller"), "{log}");
    kids.succeeds(p, "plant");
    kids.succeeds(first, "first controller");
    let plant = read_json(&json);
    assert_eq!(plant["outcome"], "survived");
    assert_eq!(plant["summary"]["faults"].as_array().unwrap().len(), 0);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn on_controller_loss_end_ends_the_run_and_exits_non_zero() {
    let _one_at_a_time = one_at_a_time();
    let ns = namespace("end");
    let d = dir("end");
    let json = d.join("plant.json");
    let mut kids = Children::new();
    let p = kids.plant(
        &ns,
        &["--pace", "0.5", "--on-controller-loss", "end"],
        &json,
        &d.join("plant.log"),
    );
    let c = kids.controller(&ns, &d.join("controller.log"));
    wait_for_tick(&ns, 50);
    kids.kill(c);
    // A run ended without its controller is a failure: non-zero, after the JSON.
    let status = kids.wait(p, "plant");
    assert!(!status.success(), "a plant that lost its controller exited 0");
    let plant = read_json(&json);
    assert_eq!(plant["outcome"], "controller_lost");
    let faults = plant["summary"]["faults"].as_array().unwrap();
    assert_eq!(faults.len(), 1);
    let tick = faults[0]["tick"].as_u64().unwrap() as usize;
    // The fallback tick is the last of the trace.
    assert_eq!(plant["t"].as_array().unwrap().len(), tick + 1);
    assert_eq!(plant["axes"][0]["source"][tick], "hold");
    let _ = std::fs::remove_dir_all(&d);
}

/// A controller that also writes malformed commands (non-finite, a seq that goes
/// backwards, the wrong axis count) before some of its good answers: a real
/// `poise plant` rejects and counts them and never acts on them, so its traces
/// still equal the in-process runner's bit for bit.
#[test]
fn malformed_commands_are_rejected_counted_and_never_acted_on() {
    let _one_at_a_time = one_at_a_time();
    use poise::ipc::{ControllerEndpoint, Incoming, STATE_END};
    let ns = namespace("malformed");
    let d = dir("malformed");
    let json = d.join("plant.json");
    let mut kids = Children::new();
    let p = kids.plant(&ns, &["--duration", "3"], &json, &d.join("plant.log"));
    let mut ep = ControllerEndpoint::open(&Namespace::new(&ns).unwrap(), Duration::from_secs(10)).unwrap();
    let mut scenario = Scenario::walk_10s();
    scenario.duration = 3.0;
    let config = RunConfig::default();
    let mut controller =
        poise::humanoid::LipmController::new(&scenario.axes, scenario.duration, &config.controller).unwrap();
    let mut sent_bad = 0;
    let start = Instant::now();
    loop {
        assert!(start.elapsed() < DEADLINE, "the plant never ended");
        let state = match ep.wait_state(Duration::from_millis(100)).unwrap() {
            Incoming::State(s) => s,
            Incoming::Quiet => continue,
        };
        if state.flags & STATE_END != 0 {
            break;
        }
        let good = poise::ipc::loops::tick(&mut controller, &state, Instant::now());
        if state.tick % 50 == 7 {
            let mut nan = good;
            nan.axes[0].cop_rate = f64::NAN;
            let mut backwards = good;
            backwards.seq -= 1;
            let mut counts = good;
            counts.axis_count = 2;
            for bad in [nan, backwards, counts] {
                ep.answer(&bad).unwrap();
                sent_bad += 1;
                // Give the plant time to read this one before it is overwritten.
                std::thread::sleep(Duration::from_millis(5));
            }
        }
        ep.answer(&good).unwrap();
    }
    kids.succeeds(p, "plant");
    let plant = read_json(&json);
    let rejected = plant["summary"]["rejected_commands"].as_u64().unwrap();
    assert_eq!(sent_bad, 18);
    assert!(
        rejected >= 1 && rejected <= sent_bad,
        "{rejected} of {sent_bad} malformed commands rejected"
    );
    eprintln!("{rejected} of {sent_bad} malformed commands seen and rejected");
    let push: Disturbance = "imp:2.4:0.05:0.5".parse().unwrap();
    let reference = poise::sim::run(&scenario, &[push], &config, &mut NoObserver, None).unwrap();
    for name in ["x", "xd", "p", "cop_rate_applied"] {
        let want: Vec<u64> = match name {
            "x" => &reference.axes[0].x,
            "xd" => &reference.axes[0].xd,
            "p" => &reference.axes[0].p,
            _ => &reference.axes[0].cop_rate_applied,
        }
        .iter()
        .map(|x| x.to_bits())
        .collect();
        assert_eq!(
            floats(&plant["axes"][0][name]),
            want,
            "a malformed command changed `{name}`"
        );
    }
    drop(ep);
    let _ = std::fs::remove_dir_all(&d);
}

/// Records the torques the plant applied at every plant step of an in-process walk.
struct Torques(Vec<Vec<f64>>);

impl poise::sim::humanoid::WalkObserver for Torques {
    fn on_step(
        &mut self,
        plant: &poise::sim::multibody::MultibodyPlant,
        _controller: &poise::humanoid::WalkingController,
    ) {
        self.0.push(plant.applied_torque().as_slice().to_vec());
    }
}

#[test]
fn humanoid_lockstep_torques_equal_the_in_process_walk_bit_for_bit() {
    use poise::sim::humanoid::{run_walk, HumanoidScenario, WalkConfig};
    let _one_at_a_time = one_at_a_time();
    let ns = namespace("g1-lockstep");
    let d = dir("g1-lockstep");
    let json = d.join("plant.json");
    let mut kids = Children::new();
    let c = kids.humanoid_controller(&ns, &d.join("controller.log"));
    let p = kids.plant(
        &ns,
        &["--robot", "g1", "--scenario", "g1-walk", "--steps", "2", "--torques"],
        &json,
        &d.join("plant.log"),
    );
    kids.succeeds(p, "plant");
    kids.succeeds(c, "controller");

    let mut scenario = HumanoidScenario::preset("g1-walk").unwrap();
    scenario.steps = 2;
    let mut reference = Torques(Vec::new());
    let walk = run_walk(&WalkConfig::new(scenario), &mut reference).unwrap();
    assert!(walk.survived(), "{:?}", walk.outcome);
    let plant = read_json(&json);
    assert_eq!(plant["outcome"], "survived", "{}", log_of(&d.join("plant.log")));
    assert_eq!(plant["summary"]["faults"].as_array().unwrap().len(), 0);
    assert_eq!(plant["summary"]["rejected_commands"], 0);
    let na = plant["na"].as_u64().unwrap() as usize;
    let applied = floats(&plant["applied_torque"]);
    assert_eq!(applied.len(), reference.0.len() * na, "plant steps × na");
    assert!(reference.0.len() > 8000, "{} plant steps", reference.0.len());
    for (step, (ours, theirs)) in applied.chunks(na).zip(&reference.0).enumerate() {
        let want: Vec<u64> = theirs.iter().map(|x| x.to_bits()).collect();
        assert_eq!(ours, &want[..], "applied torques differ at plant step {step}");
    }
    assert!(list_services(&Namespace::new(&ns).unwrap()).unwrap().is_empty());
    let _ = std::fs::remove_dir_all(&d);
}

/// Blocks until the humanoid plant has published a state of tick `k` or later.
fn wait_for_humanoid_tick(ns: &str, k: u64) {
    let services = poise::ipc::open_services_for::<poise::ipc::HumanoidState>(
        &Namespace::new(ns).unwrap(),
        "watcher",
        Duration::from_secs(5),
    )
    .unwrap();
    let sub = services.state.subscriber_builder().create().unwrap();
    let start = Instant::now();
    loop {
        while let Some(s) = sub.receive().unwrap() {
            if s.tick >= k {
                return;
            }
        }
        assert!(start.elapsed() < DEADLINE, "the plant never reached tick {k}");
        std::thread::sleep(Duration::from_micros(200));
    }
}

/// Lockstep paced at real time.
#[test]
fn a_killed_humanoid_controller_is_detected_and_the_robot_holds_its_posture() {
    killed_humanoid_controller("g1-kill", "g1-stand", 300, &["--pace", "1"]);
}

/// Mid-walk (g1-walk, 1.2 s in: the third step), lockstep paced at real time.
#[test]
fn a_humanoid_controller_killed_mid_walk_is_detected_and_the_robot_holds() {
    killed_humanoid_controller("g1-kill-walk", "g1-walk", 1200, &["--pace", "1"]);
}

#[test]
fn a_killed_humanoid_controller_is_detected_in_realtime_mode_too() {
    killed_humanoid_controller("g1-kill-rt", "g1-stand", 300, &["--mode", "realtime"]);
}

/// Kills the controller of G1 in `scenario` at tick `kill_tick` or later in the
/// plant mode `mode`: the loss detected by the lifeline within a few plant periods
/// of the SIGKILL, the hold `SafeHold`'s torques, the robot standing on it for at
/// least 0.5 s, then the run ended with a non-zero exit.
fn killed_humanoid_controller(name: &str, scenario: &str, kill_tick: u64, mode: &[&str]) {
    let _one_at_a_time = one_at_a_time();
    let ns = namespace(name);
    let d = dir(name);
    let json = d.join("plant.json");
    let mut kids = Children::new();
    // The plant's loop as a robot's low-level loop runs: under SCHED_FIFO.
    let args: Vec<&str> = [
        "--robot",
        "g1",
        "--scenario",
        scenario,
        "--connect-timeout",
        "1",
        "--rt-priority",
        "1",
    ]
    .iter()
    .chain(mode)
    .copied()
    .collect();
    let p = kids.plant(&ns, &args, &json, &d.join("plant.log"));
    let c = kids.humanoid_controller(&ns, &d.join("controller.log"));
    wait_for_humanoid_tick(&ns, kill_tick);
    let killed_at = unix_ns();
    kids.kill(c); // SIGKILL, then reaped (after the kernel's teardown)
    let dead_at = unix_ns();
    let status = kids.wait(p, "plant");
    assert!(!status.success(), "a plant that lost its controller exited 0");
    let plant = read_json(&json);
    assert_eq!(plant["outcome"], "controller_lost", "{}", log_of(&d.join("plant.log")));
    let faults = plant["summary"]["faults"].as_array().unwrap();
    assert_eq!(faults.len(), 1, "{faults:?}");
    let f = &faults[0];
    assert_eq!(f["kind"], "controller_dead");
    assert_eq!(f["fallback"], "pd_hold");
    // Detected by the lifeline, which the kernel marks before it tears the process
    // down, read by the plant's loop at every step. How soon is a latency, measured
    // by `./scripts/kill_latency.sh` (BENCHMARKS.md: 60 of 60 kills within 0.55 ms
    // under SCHED_FIFO, a tail of 1.1-1.2 ms without it); here it is printed, and the
    // test asserts the behaviour: never before the kill, then the hold below.
    let waited_ms = f["waited_ms"].as_f64().unwrap();
    let detected = f["detected_unix_ns"].as_u64().unwrap() as u128;
    let ms = |a: u128, b: u128| a.saturating_sub(b) as f64 / 1e6;
    let realtime = plant["summary"]["realtime_priority"].as_i64() == Some(1);
    eprintln!(
        "humanoid controller loss detected {:.2} ms after the SIGKILL (reaped after {:.2} ms), {waited_ms:.2} ms after the unanswered state{}",
        ms(detected, killed_at),
        ms(dead_at, killed_at),
        if realtime { "" } else { " (plant loop without SCHED_FIFO)" }
    );
    assert!(detected >= killed_at, "detected before the kill");
    // The hold: SafeHold onto the standing posture, engaged at the first hold
    // step's state (pure damping there), its target at the standing posture once
    // the ramp is over, and never zero torque.
    let hold = &plant["hold"];
    let vec = |v: &Value| -> Vec<f64> { v.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect() };
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    let (q, v, tau) = (vec(&hold["q"]), vec(&hold["v"]), vec(&hold["tau"]));
    let posture = nalgebra::DVector::from_vec(vec(&plant["posture"]));
    let model = poise::sim::multibody::Robot::G1.model().unwrap();
    let mut safe = poise::humanoid::SafeHold::new(&model, posture.clone());
    let mut want = vec![0.0; tau.len()];
    safe.torque(
        hold["t"].as_f64().unwrap(),
        &nalgebra::DVector::from_vec(q),
        &nalgebra::DVector::from_vec(v),
        &mut want,
    );
    assert_eq!(bits(&tau), bits(&want), "the hold's first torques are not SafeHold's");
    let ramp_over = hold["last_t"].as_f64().unwrap() - hold["t"].as_f64().unwrap() >= safe.ramp;
    assert!(ramp_over, "the run ended inside the hold's ramp");
    assert_eq!(
        bits(&vec(&hold["last_target"])),
        bits(posture.as_slice()),
        "the hold did not end on the standing posture"
    );
    assert!(
        vec(&hold["last_tau"]).iter().any(|x| x.abs() > 1.0),
        "the hold applied (near) zero torque"
    );
    // The robot stood on the hold for at least 0.5 s, then the run ended (no fall).
    let held = plant["held_until"].as_f64().unwrap() - hold["t"].as_f64().unwrap();
    assert!(held >= 0.5, "held only {held:.3} s");
    assert!(log_of(&d.join("plant.log")).contains("controller lost"));
    let _ = std::fs::remove_dir_all(&d);
}

/// G1's controller killed while standing, a new one started 0.3 s later: the
/// plant holds, the new controller joins the run standing on its posture, the
/// plant gives the robot back to it and the run goes to its end standing. (Killed
/// mid-walk, the robot topples forward on the hold within a second or two:
/// `crates/sim/tests/walking_controller.rs`.)
#[test]
fn a_restarted_humanoid_controller_takes_the_robot_back_from_the_hold() {
    restarted_humanoid_controller("g1-rejoin", &["--pace", "1"]);
}

#[test]
fn a_restarted_humanoid_controller_takes_the_robot_back_in_realtime_mode_too() {
    restarted_humanoid_controller("g1-rejoin-rt", &["--mode", "realtime"]);
}

fn restarted_humanoid_controller(name: &str, mode: &[&str]) {
    let _one_at_a_time = one_at_a_time();
    let ns = namespace(name);
    let d = dir(name);
    let json = d.join("plant.json");
    let mut kids = Children::new();
    let args: Vec<&str> = ["--robot", "g1", "--scenario", "g1-stand", "--connect-timeout", "2.5"]
        .iter()
        .chain(mode)
        .copied()
        .collect();
    let p = kids.plant(&ns, &args, &json, &d.join("plant.log"));
    let c1 = kids.humanoid_controller(&ns, &d.join("controller1.log"));
    wait_for_humanoid_tick(&ns, 1000);
    kids.kill(c1);
    std::thread::sleep(Duration::from_millis(300));
    let c2 = kids.humanoid_controller(&ns, &d.join("controller2.log"));
    kids.succeeds(p, "plant");
    kids.succeeds(c2, "controller");
    let plant = read_json(&json);
    assert_eq!(plant["outcome"], "survived", "{}", log_of(&d.join("plant.log")));
    let faults = plant["summary"]["faults"].as_array().unwrap();
    assert_eq!(faults.len(), 1, "{faults:?}");
    let f = &faults[0];
    assert_eq!(f["kind"], "controller_dead");
    assert_eq!(f["fallback"], "pd_hold");
    let back = f["reconnected_after_ms"].as_f64().expect("never taken back");
    assert!(back >= 250.0, "taken back after {back} ms");
    // The hold ended when the new controller answered, well before the run's end.
    let held_until = plant["held_until"].as_f64().unwrap();
    let duration = plant["duration"].as_f64().unwrap();
    assert!(held_until < duration - 1.0, "held until {held_until} of {duration} s");
    assert!(log_of(&d.join("controller2.log")).contains("joining run"));
    let plant_log = log_of(&d.join("plant.log"));
    assert!(plant_log.contains("took the robot back"));
    eprintln!(
        "{}",
        plant_log.lines().find(|l| l.contains("took the robot back")).unwrap()
    );
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn humanoid_realtime_mode_stands_on_the_wall_clock() {
    let _one_at_a_time = one_at_a_time();
    let ns = namespace("g1-realtime");
    let d = dir("g1-realtime");
    let json = d.join("plant.json");
    let mut kids = Children::new();
    let c = kids.humanoid_controller(&ns, &d.join("controller.log"));
    let p = kids.plant(
        &ns,
        &["--robot", "g1", "--scenario", "g1-stand", "--mode", "realtime"],
        &json,
        &d.join("plant.log"),
    );
    let start = Instant::now();
    kids.succeeds(p, "plant");
    let wall = start.elapsed();
    kids.succeeds(c, "controller");
    // g1-stand's 4 s take at least 4 s of wall time (8000 slots of 0.5 ms).
    assert!(wall >= Duration::from_secs(4), "4 s of real time took {wall:?}");
    let plant = read_json(&json);
    assert_eq!(plant["outcome"], "survived", "{}", log_of(&d.join("plant.log")));
    assert_eq!(plant["summary"]["mode"], "realtime");
    assert!(plant["summary"]["ticks"].as_u64().unwrap() > 100);
    assert_eq!(plant["summary"]["faults"].as_array().unwrap().len(), 0);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn humanoid_on_controller_loss_end_ends_the_run_after_the_detection_tick() {
    let _one_at_a_time = one_at_a_time();
    let ns = namespace("g1-end");
    let d = dir("g1-end");
    let json = d.join("plant.json");
    let mut kids = Children::new();
    let p = kids.plant(
        &ns,
        &[
            "--robot",
            "g1",
            "--scenario",
            "g1-stand",
            "--pace",
            "1",
            "--on-controller-loss",
            "end",
        ],
        &json,
        &d.join("plant.log"),
    );
    let c = kids.humanoid_controller(&ns, &d.join("controller.log"));
    wait_for_humanoid_tick(&ns, 100);
    kids.kill(c);
    let status = kids.wait(p, "plant");
    assert!(!status.success(), "a plant that lost its controller exited 0");
    let plant = read_json(&json);
    assert_eq!(plant["outcome"], "controller_lost", "{}", log_of(&d.join("plant.log")));
    let faults = plant["summary"]["faults"].as_array().unwrap();
    assert_eq!(faults.len(), 1, "{faults:?}");
    assert_eq!(faults[0]["fallback"], "pd_hold");
    // The hold was applied for the detection tick (its two plant steps), no longer.
    let t = faults[0]["t"].as_f64().unwrap();
    let held = plant["held_until"].as_f64().unwrap();
    assert!(plant["hold"]["t"].as_f64().unwrap() >= t);
    assert!(held - t <= 1e-3 + 1e-9, "held from {t} to {held}");
    let _ = std::fs::remove_dir_all(&d);
}
