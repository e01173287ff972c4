//! A fixed-step fourth-order Runge–Kutta integrator for the second-order scalar ODEs
//! of the LIPM tests (x'' = f(t, x, x')), the independent reference the exact
//! integrations are checked against.

/// Integrates (x, xd)' = f(t, x, xd) from t = 0 over `steps` classical RK4 steps of
/// `h`, where f returns (x', xd'); returns the final (x, xd).
pub fn rk4(f: impl Fn(f64, f64, f64) -> (f64, f64), x0: f64, xd0: f64, h: f64, steps: usize) -> (f64, f64) {
    let (mut x, mut xd) = (x0, xd0);
    for i in 0..steps {
        let t = i as f64 * h;
        let k1 = f(t, x, xd);
        let k2 = f(t + h / 2.0, x + h / 2.0 * k1.0, xd + h / 2.0 * k1.1);
        let k3 = f(t + h / 2.0, x + h / 2.0 * k2.0, xd + h / 2.0 * k2.1);
        let k4 = f(t + h, x + h * k3.0, xd + h * k3.1);
        x += h / 6.0 * (k1.0 + 2.0 * k2.0 + 2.0 * k3.0 + k4.0);
        xd += h / 6.0 * (k1.1 + 2.0 * k2.1 + 2.0 * k3.1 + k4.1);
    }
    (x, xd)
}

#[cfg(test)]
mod tests {
    #[test]
    fn harmonic_oscillator_after_one_period() {
        let tau = std::f64::consts::TAU;
        let (x, xd) = super::rk4(|_, x, xd| (xd, -x), 1.0, 0.0, tau / 1000.0, 1000);
        assert!((x - 1.0).abs() < 1e-10 && xd.abs() < 1e-10, "{x} {xd}");
    }
}
