//! Shared fixtures of the controller tests: the walk-10s timeline, a LIPM plant
//! and preview slicing.
#![allow(dead_code)]

use poise_mpc_core::{FootstepPlan, Measurement, Output, Params, Preview, Timeline};

/// walk-10s sampled at T with N samples of padding (references held constant).
pub fn walk_timeline(params: &Params, seconds: f64) -> Timeline {
    let samples = (seconds / params.dt).round() as usize + params.n + 2;
    FootstepPlan::walk_10s().sample(params.dt, samples, params.omega())
}

/// The preview at tick k for the given tracking objective.
pub fn preview_at<'a>(tl: &'a Timeline, objective: Output, k: usize, n: usize) -> Preview<'a> {
    let reference = match objective {
        Output::Cp => &tl.cp_ref[k + 1..k + 1 + n],
        _ => &tl.pref[k + 1..k + 1 + n],
    };
    Preview {
        reference,
        pmin: &tl.pmin[k + 1..k + 1 + n],
        pmax: &tl.pmax[k + 1..k + 1 + n],
    }
}

/// LIPM plant xdd = w² (x − p) + a_ext with the COP moving at a constant rate over
/// one control period (DESIGN §5), RK4 with fine substeps.
#[derive(Debug, Clone, Copy)]
pub struct Plant {
    pub x: f64,
    pub xd: f64,
    pub p: f64,
    pub w2: f64,
}

impl Plant {
    pub fn new(params: &Params) -> Self {
        Self {
            x: 0.0,
            xd: 0.0,
            p: 0.0,
            w2: params.omega().powi(2),
        }
    }

    pub fn measure(&self, push: f64) -> Measurement {
        Measurement {
            x: self.x,
            xd: self.xd,
            xdd: self.w2 * (self.x - self.p) + push,
            p: self.p,
        }
    }

    pub fn step(&mut self, pd: f64, push: f64, dt: f64) {
        let sub = 10;
        let h = dt / sub as f64;
        for _ in 0..sub {
            let f = |x: f64, xd: f64, p: f64| (xd, self.w2 * (x - p) + push);
            let (x, xd, p) = (self.x, self.xd, self.p);
            let k1 = f(x, xd, p);
            let k2 = f(x + h / 2.0 * k1.0, xd + h / 2.0 * k1.1, p + h / 2.0 * pd);
            let k3 = f(x + h / 2.0 * k2.0, xd + h / 2.0 * k2.1, p + h / 2.0 * pd);
            let k4 = f(x + h * k3.0, xd + h * k3.1, p + h * pd);
            self.x += h / 6.0 * (k1.0 + 2.0 * k2.0 + 2.0 * k3.0 + k4.0);
            self.xd += h / 6.0 * (k1.1 + 2.0 * k2.1 + 2.0 * k3.1 + k4.1);
            self.p += h * pd;
        }
    }
}

/// ‖a − b‖ ≤ tol (‖b‖ + 1e-9)?
pub fn rel_close(a: &[f64], b: &[f64], tol: f64) -> (bool, f64) {
    let num: f64 = a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum::<f64>().sqrt();
    let den: f64 = b.iter().map(|y| y * y).sum::<f64>().sqrt();
    (num <= tol * (den + 1e-9), num / (den + 1e-9))
}
