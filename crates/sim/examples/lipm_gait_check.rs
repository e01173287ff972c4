use poise_sim::humanoid::GaitPlan;
use poise_sim::{run, NoObserver, RunConfig, StepTiming};
fn main() {
    let ws: f64 = std::env::args().nth(1).map(|s| s.parse().unwrap()).unwrap_or(0.4);
    let gait = GaitPlan::straight(
        2,
        0.2,
        0.237,
        StepTiming {
            weight_shift: ws,
            ..StepTiming::default()
        },
        [0.085, 0.025],
    );
    let s = gait.scenario("x", gait.end_of_walk() + 4.0).unwrap();
    let mut c = RunConfig::default();
    c.params.zc = 0.693;
    let r = run(&s, &[], &c, &mut NoObserver, None).unwrap();
    println!("{:?}", r.outcome);
    let ax: usize = std::env::args().nth(2).map(|s| s.parse().unwrap()).unwrap_or(1);
    let tr = &r.axes[ax];
    for i in (60..r.axes[1].x.len()).step_by(3) {
        println!(
            "{:.2} y {:+.4} yd {:+.3} p {:+.4} pref {:+.4} [{:+.3},{:+.3}]",
            i as f64 * 0.01,
            tr.x[i],
            tr.xd[i],
            tr.p[i],
            tr.pref[i],
            tr.pmin[i],
            tr.pmax[i]
        );
    }
}
