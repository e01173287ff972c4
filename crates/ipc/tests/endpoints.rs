//! The plant and controller endpoints in one process, on a namespace of their
//! own: the lockstep round trip, malformed messages rejected and counted in both
//! directions, peer liveness, and the permissions of the shared memory.

use std::time::Duration;

use poise_ipc::*;

const T: Duration = Duration::from_secs(5);

fn ns(name: &str) -> Namespace {
    Namespace::new(&format!("test-{}-{name}", std::process::id())).unwrap()
}

fn state(axes: u32) -> PlantState {
    let mut s = PlantState {
        axis_count: axes,
        flags: STATE_RUNNING,
        ..PlantState::default()
    };
    s.axes[0] = AxisState {
        x: 0.1,
        xd: 0.2,
        xdd: 0.3,
        p: 0.4,
    };
    s
}

fn answer_to(s: &PlantState) -> ControllerCommand {
    let mut c = ControllerCommand {
        run_id: s.run_id,
        seq: s.seq,
        tick: s.tick,
        axis_count: s.axis_count,
        ..ControllerCommand::default()
    };
    c.axes[0].cop_rate = 0.5;
    c
}

fn wait(plant: &mut PlantEndpoint, seq: u64, axes: u32, timeout: Duration) -> Answer {
    plant
        .wait_command(seq, axes, timeout, Duration::from_millis(2), Duration::from_millis(2))
        .unwrap()
}

#[test]
fn lockstep_round_trip_and_rejections() {
    let ns = ns("roundtrip");
    let mut plant = PlantEndpoint::open(&ns, T).unwrap();
    assert_eq!(plant.controller(), Peer::Absent);
    let mut ctrl = ControllerEndpoint::open(&ns, T).unwrap();
    assert_eq!(plant.controller(), Peer::Alive);
    assert_eq!(ctrl.plant(), Peer::Alive);

    // A good round trip: the state arrives bit for bit, the answer is accepted.
    let mut s = state(1);
    let seq = plant.publish(&mut s).unwrap();
    let got = match ctrl.wait_state(T).unwrap() {
        Incoming::State(g) => g,
        Incoming::Quiet => panic!("no state"),
    };
    assert_eq!(got, s);
    ctrl.answer(&answer_to(&got)).unwrap();
    assert_eq!(wait(&mut plant, seq, 1, T), Answer::Command(answer_to(&got)));

    // Malformed commands for the next state: each is rejected and counted, and
    // the good one after them is still accepted.
    let mut s = state(1);
    let seq = plant.publish(&mut s).unwrap();
    let got = match ctrl.wait_state(T).unwrap() {
        Incoming::State(g) => g,
        Incoming::Quiet => panic!("no state"),
    };
    let good = answer_to(&got);
    let bad: [(ControllerCommand, &str); 5] = [
        (
            {
                let mut c = good;
                c.axes[0].cop_rate = f64::NAN;
                c
            },
            "nan",
        ),
        (
            {
                let mut c = good;
                c.seq -= 1;
                c
            },
            "backwards",
        ),
        (
            {
                let mut c = good;
                c.axis_count = 2;
                c
            },
            "axis count",
        ),
        (
            {
                let mut c = good;
                c.tau_count = 1000;
                c
            },
            "tau count",
        ),
        (
            {
                let mut c = good;
                c.run_id ^= 1;
                c
            },
            "other run",
        ),
    ];
    for (i, (c, what)) in bad.iter().enumerate() {
        ctrl.answer(c).unwrap();
        assert_eq!(
            wait(&mut plant, seq, 1, Duration::from_millis(20)),
            Answer::Late,
            "{what} was accepted"
        );
        assert_eq!(plant.rejections.total(), i as u64 + 1, "{what} was not counted");
    }
    let r = plant.rejections;
    assert_eq!((r.non_finite, r.stale_sequence, r.bad_count), (1, 2, 2));
    ctrl.answer(&good).unwrap();
    assert_eq!(wait(&mut plant, seq, 1, T), Answer::Command(good));

    // Malformed states, from a second publisher on the state service: rejected
    // and counted by the controller, which then takes the next good state.
    let rogue = plant.services().state.publisher_builder().create().unwrap();
    let mut nan = got;
    nan.seq += 1;
    nan.axes[0].x = f64::INFINITY;
    let mut backwards = got;
    backwards.seq -= 1;
    let mut counts = got;
    counts.seq += 1;
    counts.nq = 65;
    for m in [nan, backwards, counts] {
        rogue.send_copy(m).unwrap();
    }
    assert_eq!(ctrl.poll_state().unwrap(), None);
    let r = ctrl.rejections;
    assert_eq!((r.non_finite, r.stale_sequence, r.bad_count, r.total()), (1, 1, 1, 3));
    let mut s = state(1);
    plant.publish(&mut s).unwrap();
    assert_eq!(ctrl.poll_state().unwrap(), Some(s));
}

/// Real time: an answer to state s that arrives after state s + 1 was published
/// is late, not malformed: counted apart and not acted on.
#[test]
fn a_late_answer_is_counted_apart_from_rejections() {
    let ns = ns("late");
    let mut plant = PlantEndpoint::open(&ns, T).unwrap();
    let mut ctrl = ControllerEndpoint::open(&ns, T).unwrap();
    let mut s1 = state(1);
    plant.publish(&mut s1).unwrap();
    let mut s2 = state(1);
    let seq2 = plant.publish(&mut s2).unwrap();
    ctrl.answer(&answer_to(&s1)).unwrap();
    assert_eq!(plant.poll_command(seq2, 1), None);
    assert_eq!((plant.late_answers, plant.rejections.total()), (1, 0));
    ctrl.answer(&answer_to(&s2)).unwrap();
    assert_eq!(plant.poll_command(seq2, 1), Some(answer_to(&s2)));
    // Answering s1 again now goes backwards: malformed.
    ctrl.answer(&answer_to(&s1)).unwrap();
    assert_eq!(plant.poll_command(seq2, 1), None);
    assert_eq!(plant.rejections.stale_sequence, 1);
}

#[test]
fn a_dropped_controller_reads_as_absent_and_a_new_one_connects() {
    let ns = ns("reconnect");
    let mut plant = PlantEndpoint::open(&ns, T).unwrap();
    let ctrl = ControllerEndpoint::open(&ns, T).unwrap();
    assert_eq!(plant.controller(), Peer::Alive);
    drop(ctrl);
    assert_eq!(plant.controller(), Peer::Absent);
    let mut s = state(1);
    let seq = plant.publish(&mut s).unwrap();
    assert_eq!(wait(&mut plant, seq, 1, T), Answer::Lost(Peer::Absent));
    // A new controller receives the last state (history 1) and answers it.
    let mut ctrl = ControllerEndpoint::open(&ns, T).unwrap();
    plant.update_connections().unwrap();
    let got = match ctrl.wait_state(T).unwrap() {
        Incoming::State(g) => g,
        Incoming::Quiet => panic!("the late controller did not get the last state"),
    };
    assert_eq!(got.seq, seq);
    ctrl.answer(&answer_to(&got)).unwrap();
    assert!(matches!(wait(&mut plant, seq, 1, T), Answer::Command(_)));
}

#[test]
fn services_are_named_under_the_namespace_and_removed_after_use() {
    let ns = ns("names");
    {
        let p = ns.prefix();
        let names = |leaves: &[&str]| -> Vec<String> { leaves.iter().map(|l| format!("{p}{l}")).collect() };
        let _plant = PlantEndpoint::open(&ns, T).unwrap();
        assert_eq!(
            list_services(&ns).unwrap(),
            names(&["command_ready", "heartbeat", "state", "state_ready"])
        );
        // The command blackboard is the controller's to create.
        let _ctrl = ControllerEndpoint::open(&ns, T).unwrap();
        assert_eq!(
            list_services(&ns).unwrap(),
            names(&["command", "command_ready", "heartbeat", "state", "state_ready"])
        );
    }
    assert_eq!(list_services(&ns).unwrap(), Vec::<String>::new());
    assert!(Namespace::new("bad/name").is_err());
    assert!(Namespace::new("").is_err());
}

/// LAYOUT.md "Permissions": every segment and file iceoryx2 creates for our
/// services is readable and writable by its owner only, except the one global
/// 16-byte id counter (`*.global_mgmt`) that iceoryx2 shares between users.
#[test]
fn shared_memory_is_for_the_owner_only() {
    use std::os::unix::fs::MetadataExt;
    let ns = ns("perm");
    let _plant = PlantEndpoint::open(&ns, T).unwrap();
    let _ctrl = ControllerEndpoint::open(&ns, T).unwrap();
    // SAFETY: geteuid has no preconditions.
    let uid = unsafe { libc::geteuid() };
    let mut checked = 0;
    let mut check_dir = |dir: &std::path::Path, recurse: bool| {
        let mut stack = vec![dir.to_path_buf()];
        while let Some(d) = stack.pop() {
            let Ok(entries) = std::fs::read_dir(&d) else { continue };
            for e in entries.flatten() {
                let name = e.file_name().to_string_lossy().to_string();
                let Ok(meta) = e.metadata() else { continue }; // removed meanwhile
                if meta.is_dir() {
                    if recurse {
                        stack.push(e.path());
                    }
                    continue;
                }
                if !name.starts_with("iox2_") || name.ends_with(".global_mgmt") || meta.uid() != uid {
                    continue;
                }
                assert_eq!(
                    meta.mode() & 0o077,
                    0,
                    "{} has mode {:o}",
                    e.path().display(),
                    meta.mode() & 0o777
                );
                checked += 1;
            }
        }
    };
    check_dir(std::path::Path::new("/dev/shm"), false);
    // iceoryx2 0.10's default root (config `global.root-path`), whatever TMPDIR says.
    check_dir(std::path::Path::new("/tmp/iceoryx2"), true);
    // State, heartbeat, blackboard, events and node files: many more than ten.
    assert!(checked >= 10, "only {checked} iceoryx2 files found");
}
