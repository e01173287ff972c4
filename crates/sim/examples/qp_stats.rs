use poise_sim::humanoid::*;
struct Obs {
    last: [u32; 2],
    rows: Vec<(usize, u32, f64)>,
    n: usize,
}
impl WalkObserver for Obs {
    fn on_step(&mut self, _p: &poise_sim::multibody::MultibodyPlant, s: &HumanoidStack) {
        self.n += 1;
        for a in 0..2 {
            let c = &s.mpc_commands()[a];
            let key = (c.solve_time_us * 1000.0) as u32;
            if key != self.last[a] {
                self.last[a] = key;
                self.rows.push((a, c.iterations, c.solve_time_us));
            }
        }
    }
}
fn main() {
    let sc: String = std::env::args().nth(1).unwrap_or("g1-walk".into());
    let cfg = WalkConfig::new(HumanoidScenario::preset(&sc).unwrap());
    let mut o = Obs {
        last: [0; 2],
        rows: vec![],
        n: 0,
    };
    let r = run_walk(&cfg, &mut o).unwrap();
    println!("survived {}", r.survived());
    for a in 0..2 {
        let mut v: Vec<_> = o.rows.iter().filter(|r| r.0 == a).collect();
        let n = v.len();
        let solved: Vec<_> = v.iter().filter(|r| r.1 > 0).map(|r| **r).collect();
        let it: f64 = solved.iter().map(|r| r.1 as f64).sum::<f64>() / solved.len().max(1) as f64;
        let tpi: f64 = solved.iter().map(|r| r.2 / r.1 as f64).sum::<f64>() / solved.len().max(1) as f64;
        v.sort_by(|a, b| a.2.partial_cmp(&b.2).unwrap());
        let mut hist = [0usize; 60];
        for r in &solved {
            hist[(r.1 as usize).min(59)] += 1;
        }
        println!(
            "axis {a}: {n} QPs, {} with solver, mean it {it:.1}, mean us/it {tpi:.1}, p99 {:.0} max {:.0}",
            solved.len(),
            v[n * 99 / 100].2,
            v[n - 1].2
        );
        println!(
            "  it hist {:?}",
            hist.iter().enumerate().filter(|x| *x.1 > 0).collect::<Vec<_>>()
        );
    }
}
