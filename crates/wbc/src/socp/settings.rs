//! Settings shared by the SOCP backends.

/// Settings shared by the backends (Clarabel style: defaults per field).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SocpSettings {
    /// Iteration limit (default 100).
    pub max_iter: u32,
    /// Relative primal/dual feasibility and gap tolerance (default 1e-10).
    pub tolerance: f64,
    /// Iterative-refinement steps per reduced KKT solve of [`DenseIpm`] (default
    /// 0: once ds comes from the primal linearisation no test case needed it, the
    /// infeasible command included, and one step costs 12 % of the tick's
    /// instructions). Clarabel ignores it.
    pub refinement_steps: u32,
}

impl Default for SocpSettings {
    fn default() -> Self {
        SocpSettings {
            max_iter: 100,
            tolerance: 1e-10,
            refinement_steps: 0,
        }
    }
}
