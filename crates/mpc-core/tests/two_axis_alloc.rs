//! DESIGN §9 for [`TwoAxisMpc`]: after construction a tick allocates nothing on either
//! thread. A counting allocator that counts every thread watches 1,000 closed-loop ticks
//! of walk-10s with pushes on both axes, infeasible ticks and input errors on each axis.
//! `harness = false`: no test-harness thread runs beside the measurement.

mod common;

use common::{preview_at, walk_timeline, Plant};
use poise_mpc_core::{CommandSource, Measurement, MpcConfig, Output, Preview, TwoAxisMpc, TwoAxisSettings};

#[global_allocator]
static ALLOCATOR: poise_test_support::CountingAllocator = poise_test_support::CountingAllocator;
use poise_test_support::{allocations_on_every_thread_in, assert_the_counter_counts};

fn main() {
    assert_the_counter_counts();
    let ((), n) = allocations_on_every_thread_in(|| {
        let t = std::thread::spawn(|| drop(std::hint::black_box(vec![1u8; 64])));
        t.join().unwrap();
    });
    assert!(
        n >= 2,
        "the every-thread counter missed another thread's allocation ({n})"
    );

    let config = MpcConfig::default();
    let params = config.params;
    let n = params.n;
    let tl = walk_timeline(&params, 10.0);
    // The worker parks between some ticks (a spin shorter than a tick) and not between
    // others, so both ways of waking it are counted.
    let settings = TwoAxisSettings::default().worker_spin(std::time::Duration::from_micros(50));
    let mut pair = TwoAxisMpc::symmetric(config, settings).unwrap();
    let (mut px, mut py) = (Plant::new(&params), Plant::new(&params));
    let shifted_min: Vec<f64> = tl.pmin.iter().map(|v| v + 0.4).collect();
    let shifted_max: Vec<f64> = tl.pmax.iter().map(|v| v + 0.4).collect();
    let bad = Measurement {
        x: f64::NAN,
        ..Measurement::default()
    };
    let mut solver_ticks = [0usize; 2];
    let mut errors = [0usize; 2];
    let ((), allocations) = allocations_on_every_thread_in(|| {
        for k in 0..1000 {
            let (push_x, push_y) = match k {
                240..=244 | 260..=264 => (2.0, 0.0),
                280..=284 => (2.0, -2.0),
                400..=404 => (0.0, 1.5),
                _ => (0.0, 0.0),
            };
            let (mx, my) = (px.measure(push_x), py.measure(push_y));
            let preview = preview_at(&tl, Output::Cop, k, n);
            let infeasible = Preview {
                pmin: &shifted_min[k + 1..k + 1 + n],
                pmax: &shifted_max[k + 1..k + 1 + n],
                ..preview
            };
            let short = Preview {
                reference: &tl.pref[..n - 1],
                ..preview
            };
            let py_k = if k % 50 == 25 { infeasible } else { preview };
            if k % 97 == 0 {
                let cmds = pair.step(&bad, &preview, &my, &short);
                errors[0] += usize::from(cmds.x.is_err());
                errors[1] += usize::from(cmds.y.is_err());
            }
            if k % 3 == 0 {
                std::thread::sleep(std::time::Duration::from_micros(200));
            }
            let cmds = pair.step(&mx, &preview, &my, &py_k);
            let (cx, cy) = (cmds.x.unwrap(), cmds.y.unwrap());
            solver_ticks[0] += usize::from(cx.source != CommandSource::FastPath);
            solver_ticks[1] += usize::from(cy.source != CommandSource::FastPath);
            let (ux, uy) = (cx.cop_rate, cy.cop_rate);
            px.step(ux.clamp(-2.0, 2.0), push_x, params.dt);
            py.step(uy.clamp(-2.0, 2.0), push_y, params.dt);
        }
    });
    assert_eq!(allocations, 0, "{allocations} allocations over both threads");
    assert!(errors == [11, 11], "input errors seen: {errors:?}");
    assert!(
        solver_ticks[0] > 10 && solver_ticks[1] > 30,
        "solver ticks {solver_ticks:?}"
    );
    println!("two_axis_alloc: 1000 ticks, 0 allocations on either thread; solver ticks {solver_ticks:?}");
}
