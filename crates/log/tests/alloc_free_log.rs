//! `record` allocates nothing on the calling thread after `McapLogger::create`
//! (DESIGN §9); the writer thread allocates freely, and is not counted.

use poise_log::{LogSample, LogSink, LoggerConfig, McapLogger};

#[global_allocator]
static ALLOCATOR: poise_test_support::CountingAllocator = poise_test_support::CountingAllocator;
use poise_test_support::assert_the_counter_counts;

/// Allocations made by `f` on this thread.
fn allocations_in(f: impl FnOnce()) -> usize {
    poise_test_support::allocations_in(f).1
}

const N: usize = 250;

#[test]
fn the_counter_counts() {
    assert_the_counter_counts();
}

#[test]
fn record_does_not_allocate() {
    let dir = std::env::temp_dir().join(format!("poise-alloc-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("alloc.mcap");
    let config = LoggerConfig {
        capacity: 2048,
        ..LoggerConfig::new(N)
    };
    let mut logger = McapLogger::create(&path, config).unwrap();
    let mut source = LogSample::new(N, 2);
    source.axes[1].status = "Solved";
    let predicted: Vec<f64> = (0..N).map(|i| i as f64 * 1e-3).collect();
    let n = allocations_in(|| {
        for k in 0..500 {
            logger.record_with(|s| {
                s.t = k as f64 * 0.01;
                for axis in &mut s.axes {
                    axis.x = k as f64;
                    axis.status = "Solved";
                    axis.source = "Qp";
                    axis.predicted_cop.copy_from_slice(&predicted);
                }
            });
            source.t = (500 + k) as f64 * 0.01;
            logger.record(&source);
        }
    });
    assert_eq!(n, 0, "1000 record calls allocated {n} times");
    assert_eq!((logger.recorded(), logger.dropped()), (1000, 0));
    let summary = logger.finish().unwrap();
    assert_eq!(summary.written, 1000);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn dropping_does_not_allocate() {
    let dir = std::env::temp_dir().join(format!("poise-alloc-drop-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let config = LoggerConfig {
        capacity: 1,
        ..LoggerConfig::new(N)
    };
    let mut logger = McapLogger::create(dir.join("drop.mcap"), config).unwrap();
    let n = allocations_in(|| {
        for k in 0..1000 {
            logger.record_with(|s| s.t = k as f64);
        }
    });
    assert_eq!(n, 0, "record with a full ring allocated {n} times");
    assert!(logger.dropped() > 0);
    logger.finish().unwrap();
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn robot_record_does_not_allocate() {
    use poise_log::{ContactSample, RobotLogConfig, RobotLogger};
    const G1: &str = include_str!("../../rbd/robots/g1_29dof_rev_1_0.urdf");
    let dir = std::env::temp_dir().join(format!("poise-alloc-robot-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let model = poise_rbd::Model::from_urdf_str(G1, poise_rbd::BaseKind::Floating).unwrap();
    let mut data = poise_rbd::Data::new(&model);
    let q = poise_rbd::neutral(&model);
    poise_rbd::forward_kinematics(&model, &mut data, &q).unwrap();
    poise_rbd::frame_placements(&model, &mut data);
    let v = vec![0.1; model.nv];
    let points: Vec<String> = (0..8).map(|i| format!("p{i}")).collect();
    let config = RobotLogConfig {
        capacity: 600,
        ..RobotLogConfig::new(G1, points, vec!["left".into(), "right".into()])
    };
    let mut logger = RobotLogger::create(dir.join("robot.mcap"), &model, config).unwrap();
    let layout = logger.layout().clone();
    let n = allocations_in(|| {
        for k in 0..500 {
            logger.record_with(|s| {
                s.t = k as f64 * 0.002;
                s.set_kinematics(&layout, &data, q.as_slice(), Some(&v), Some(&v));
                s.contacts.fill(ContactSample {
                    position: [0.0; 3],
                    force: [0.0, 0.0, 40.0],
                });
                s.com = [0.0, 0.0, 0.7];
            });
        }
    });
    assert_eq!(n, 0, "500 robot records allocated {n} times");
    assert_eq!(logger.dropped(), 0);
    assert_eq!(logger.finish().unwrap().written, 500);
    std::fs::remove_dir_all(&dir).ok();
}
