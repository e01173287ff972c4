//! The LIPM plant of DESIGN §5, integrated exactly for a COP that moves linearly.
//!
//! Over a step of length h with COP p(t) = p0 + pd t and a constant external
//! acceleration a, xdd = w² (x − p(t)) + a has the particular solution
//! x_p(t) = p(t) − a / w², and the deviation e = x − x_p obeys e'' = w² e:
//! e(h) = e0 cosh(w h) + (ė0 / w) sinh(w h). No integration error at any step size.

use poise_mpc_core::{Measurement, Params};

/// One axis of the LIPM with a rate-limited COP actuator.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LipmPlant {
    /// w = sqrt(g / zc).
    pub omega: f64,
    /// COP-rate limit of the actuator, m/s.
    pub pd_max: f64,
    /// COM position, m.
    pub x: f64,
    /// COM velocity, m/s.
    pub xd: f64,
    /// Real COP p*, m.
    pub p: f64,
}

impl LipmPlant {
    /// At rest at the origin.
    pub fn new(params: &Params, pd_max: f64) -> Self {
        Self {
            omega: params.omega(),
            pd_max,
            x: 0.0,
            xd: 0.0,
            p: 0.0,
        }
    }

    /// The measurement of DESIGN §5: x, xd, the real acceleration (push included) and p*.
    pub fn measure(&self, a_ext: f64) -> Measurement {
        Measurement {
            x: self.x,
            xd: self.xd,
            xdd: self.omega.powi(2) * (self.x - self.p) + a_ext,
            p: self.p,
        }
    }

    /// Saturates a COP-rate command to the actuator limit.
    pub fn saturate(&self, pd_cmd: f64) -> f64 {
        pd_cmd.clamp(-self.pd_max, self.pd_max)
    }

    /// Advances by `h` with COP rate `pd` (already saturated) and push `a_ext`, exactly.
    pub fn advance(&mut self, pd: f64, a_ext: f64, h: f64) {
        let w = self.omega;
        let offset = a_ext / (w * w);
        let e0 = self.x - (self.p - offset);
        let ed0 = self.xd - pd;
        let (s, c) = ((w * h).sinh(), (w * h).cosh());
        let p1 = self.p + pd * h;
        self.x = p1 - offset + e0 * c + ed0 / w * s;
        self.xd = pd + e0 * w * s + ed0 * c;
        self.p = p1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Exact integration against a fine RK4 of xdd = w² (x − p0 − pd t) + a.
    #[test]
    fn exact_step_matches_fine_rk4() {
        let params = Params::default();
        let mut plant = LipmPlant {
            x: 0.05,
            xd: -0.2,
            p: 0.01,
            ..LipmPlant::new(&params, 2.0)
        };
        let (pd, a, h) = (0.7, 0.9, 0.01);
        let w2 = params.omega().powi(2);
        let sub = 10_000;
        let f = |t: f64, x: f64, xd: f64| (xd, w2 * (x - 0.01 - pd * t) + a);
        let (x, xd) = poise_test_support::rk4(f, plant.x, plant.xd, h / sub as f64, sub);
        plant.advance(pd, a, h);
        assert!(
            (plant.x - x).abs() < 1e-13 && (plant.xd - xd).abs() < 1e-12,
            "{plant:?} vs {x} {xd}"
        );
        assert!((plant.p - (0.01 + pd * h)).abs() < 1e-15);
    }

    #[test]
    fn measurement_includes_the_push_and_commands_saturate() {
        let params = Params::default();
        let plant = LipmPlant {
            x: 0.1,
            ..LipmPlant::new(&params, 2.0)
        };
        let m = plant.measure(0.5);
        assert!((m.xdd - (params.omega().powi(2) * 0.1 + 0.5)).abs() < 1e-12);
        assert_eq!(plant.saturate(5.0), 2.0);
        assert_eq!(plant.saturate(-5.0), -2.0);
    }
}
