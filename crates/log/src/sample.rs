//! The plain data logged per MPC tick. Every buffer is sized at construction.

/// How many axes a sample holds: x (sagittal) and y (lateral).
pub const MAX_AXES: usize = 2;

/// One axis of one MPC tick, in signal groups (each group is one MCAP channel).
#[derive(Debug, Clone, PartialEq)]
pub struct AxisSample {
    // state group (`/state`)
    /// COM position, m.
    pub x: f64,
    /// COM velocity, m/s.
    pub xd: f64,
    /// COM acceleration as measured (push included), m/s².
    pub xdd: f64,
    /// Real COP p*, m.
    pub p: f64,
    /// Capture point x + xd / w, m.
    pub cp: f64,
    // reference and support polygon group (`/reference`)
    /// COP (ZMP) reference, m.
    pub pref: f64,
    /// Capture-point reference, m.
    pub cp_ref: f64,
    /// Support polygon lower bound, m.
    pub pmin: f64,
    /// Support polygon upper bound, m.
    pub pmax: f64,
    // command group (`/command`)
    /// First input of the QP solution.
    pub u0: f64,
    /// COP rate the controller asked for, m/s.
    pub cop_rate_cmd: f64,
    /// COP rate after actuator saturation, m/s.
    pub cop_rate_applied: f64,
    /// COP at the next tick under the applied rate, m.
    pub next_cop: f64,
    /// COP predicted over the horizon, length N. Write it in place.
    pub predicted_cop: Vec<f64>,
    // solver group (`/solver`)
    /// QP status name (e.g. "Solved").
    pub status: &'static str,
    /// Where the command came from (e.g. "Qp", "FastPath").
    pub source: &'static str,
    /// Solver iterations.
    pub iterations: u32,
    /// Wall time of the solve, µs.
    pub solve_time_us: f64,
    /// Primal residual of the solution.
    pub primal_residual: f64,
    // disturbance group (`/disturbance`)
    /// External acceleration applied to the plant, m/s².
    pub a_ext: f64,
}

impl AxisSample {
    /// All zeros, empty names, a predicted COP of length `horizon`.
    pub fn new(horizon: usize) -> Self {
        Self {
            x: 0.0,
            xd: 0.0,
            xdd: 0.0,
            p: 0.0,
            cp: 0.0,
            pref: 0.0,
            cp_ref: 0.0,
            pmin: 0.0,
            pmax: 0.0,
            u0: 0.0,
            cop_rate_cmd: 0.0,
            cop_rate_applied: 0.0,
            next_cop: 0.0,
            predicted_cop: vec![0.0; horizon],
            status: "",
            source: "",
            iterations: 0,
            solve_time_us: 0.0,
            primal_residual: 0.0,
            a_ext: 0.0,
        }
    }

    /// Copies every field of `other` without allocating: the predicted COP keeps this
    /// sample's length, copying the common prefix and zeroing any rest.
    pub fn copy_from(&mut self, other: &AxisSample) {
        let Self {
            x,
            xd,
            xdd,
            p,
            cp,
            pref,
            cp_ref,
            pmin,
            pmax,
            u0,
            cop_rate_cmd,
            cop_rate_applied,
            next_cop,
            predicted_cop,
            status,
            source,
            iterations,
            solve_time_us,
            primal_residual,
            a_ext,
        } = self;
        (*x, *xd, *xdd, *p, *cp) = (other.x, other.xd, other.xdd, other.p, other.cp);
        (*pref, *cp_ref, *pmin, *pmax) = (other.pref, other.cp_ref, other.pmin, other.pmax);
        (*u0, *cop_rate_cmd, *cop_rate_applied, *next_cop) =
            (other.u0, other.cop_rate_cmd, other.cop_rate_applied, other.next_cop);
        let n = predicted_cop.len().min(other.predicted_cop.len());
        predicted_cop[..n].copy_from_slice(&other.predicted_cop[..n]);
        predicted_cop[n..].fill(0.0);
        (*status, *source, *iterations) = (other.status, other.source, other.iterations);
        (*solve_time_us, *primal_residual) = (other.solve_time_us, other.primal_residual);
        *a_ext = other.a_ext;
    }
}

/// One MPC tick of one run (both axes), as logged.
#[derive(Debug, Clone, PartialEq)]
pub struct LogSample {
    /// Tick time, s. MCAP log and publish times are this in ns.
    pub t: f64,
    /// x (sagittal) then y (lateral); only the first `axis_count` are logged.
    pub axes: [AxisSample; MAX_AXES],
    /// How many of `axes` are live (1 or 2).
    pub axis_count: usize,
}

impl LogSample {
    /// A zeroed sample with `axis_count` live axes and predicted COPs of length `horizon`.
    pub fn new(horizon: usize, axis_count: usize) -> Self {
        Self {
            t: 0.0,
            axes: [AxisSample::new(horizon), AxisSample::new(horizon)],
            axis_count: axis_count.min(MAX_AXES),
        }
    }

    /// The live axes.
    pub fn live_axes(&self) -> &[AxisSample] {
        &self.axes[..self.axis_count.min(MAX_AXES)]
    }

    /// Copies `other` into this sample without allocating (see [`AxisSample::copy_from`]).
    pub fn copy_from(&mut self, other: &LogSample) {
        self.t = other.t;
        self.axis_count = other.axis_count.min(MAX_AXES);
        for (mine, theirs) in self.axes.iter_mut().zip(&other.axes) {
            mine.copy_from(theirs);
        }
    }
}
