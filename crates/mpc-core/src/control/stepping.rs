//! The footstep-adapting MPC of one axis (DESIGN §14): formulation D (or C, D', E, for
//! comparison) with the next two footsteps as decision variables
//! ([`SteppingStructure`]), solved by the Riccati IPM every tick without allocating.
//!
//! Per tick: validate the measurement and the preview (typed errors, nothing changed),
//! write the QP's vectors and solve. The solver's own fast path returns the
//! unconstrained optimum when it meets every row (then the footsteps are the nominal
//! ones). With soft ZMP rows (the default) the QP always has a solution; should the
//! solver still fail, the last plan is shifted by one step and kept, its footstep
//! offsets unchanged ([`CommandSource::ShiftedPlan`]).
//!
//! The axes stay separable: the caller fixes the heading (a turning gait's footstep
//! frames come from the yaw command first) and gives each axis its bounds in that
//! frame, so the two QPs are independent as in [`crate::Mpc`].

use std::time::{Duration, Instant};

use nalgebra::DMatrix;

use crate::condense::CondensedOcp;
use crate::control::mpc::{hold_input, CommandSource, Measurement, MpcSetupError, Preview, StepError, TickProgress};
use crate::problem::model::{Formulation, Output};
use crate::problem::mpc_qp::ConstraintSet;
use crate::problem::params::Params;
use crate::problem::stepping_qp::{SteppingPreview, SteppingStructure, ADAPTED_STEPS};
use crate::problem::OcpQp;
use crate::solvers::backend::{QpBackend, QpStatus, SolveInfo, SolveProgress};
use crate::solvers::{IpmSettings, RiccatiIpm};

/// What a [`SteppingMpc`] is built from. Defaults: formulation D, DESIGN's parameters,
/// COP tracking, soft ZMP rows at [`ConstraintSet::DEFAULT_SOFT_WEIGHT`], a footstep
/// weight of 1.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SteppingConfig {
    /// C, D', D or E (A and B have no COP state for a footstep to move).
    pub formulation: Formulation,
    pub params: Params,
    /// The tracked output: the COP or the CP.
    pub objective: Output,
    /// COP-rate limit, m/s.
    pub pd_max: f64,
    /// The ZMP rows: soft (default) or hard. Hard rows make a strong push an
    /// infeasible QP; soft ones let the footsteps and the penalty share it.
    pub constraints: ConstraintSet,
    /// W of ½ W δ², the cost of moving a footstep by δ from its nominal place, in the
    /// tracking cost's units (Q = 1 per m² and stage).
    pub step_weight: f64,
    /// W_c of ½ W_c (δ − anchor)², the cost of moving a footstep from where the last
    /// tick put it ([`SteppingStructure::with_change_weight`]); 0: none.
    pub step_change_weight: f64,
    pub ipm: IpmSettings,
}

impl Default for SteppingConfig {
    fn default() -> Self {
        Self {
            formulation: Formulation::D,
            params: Params::default(),
            objective: Output::Cop,
            pd_max: 2.0,
            constraints: ConstraintSet::soft(),
            step_weight: 1.0,
            step_change_weight: 0.0,
            ipm: IpmSettings::default(),
        }
    }
}

impl SteppingConfig {
    /// The most stages a stepping MPC is built for (as [`crate::MpcConfig::MAX_HORIZON`]).
    pub const MAX_HORIZON: usize = 10_000;

    pub fn horizon(mut self, n: usize) -> Self {
        self.params.n = n;
        self
    }

    pub fn formulation(mut self, formulation: Formulation) -> Self {
        self.formulation = formulation;
        self
    }

    pub fn validate(&self) -> Result<(), MpcSetupError> {
        self.params.validate().map_err(crate::ModelError::from)?;
        if matches!(self.formulation, Formulation::A | Formulation::B) {
            return Err(crate::ModelError::OutputUnavailable {
                formulation: self.formulation,
                output: Output::Cop,
            }
            .into());
        }
        if !matches!(self.objective, Output::Cop | Output::Cp) {
            return Err(MpcSetupError::BadObjective(self.objective));
        }
        if !(self.pd_max.is_finite() && self.pd_max > 0.0) {
            return Err(MpcSetupError::BadPdMax(self.pd_max));
        }
        if let ConstraintSet::SoftZmp { weight } = self.constraints {
            if !(weight.is_finite() && weight > 0.0) {
                return Err(MpcSetupError::BadSoftWeight(weight));
            }
        }
        if !(self.step_weight.is_finite() && self.step_weight > 0.0) {
            return Err(MpcSetupError::BadStepWeight(self.step_weight));
        }
        if !(self.step_change_weight.is_finite() && self.step_change_weight >= 0.0) {
            return Err(MpcSetupError::BadStepWeight(self.step_change_weight));
        }
        if self.params.n > Self::MAX_HORIZON {
            return Err(MpcSetupError::HorizonTooLong {
                n: self.params.n,
                max: Self::MAX_HORIZON,
                backend: crate::BackendKind::Riccati,
            });
        }
        Ok(())
    }
}

/// One tick's result. Trajectories borrow the controller's buffers.
#[derive(Debug, Clone, Copy)]
pub struct SteppingCommand<'a> {
    /// The input u_0 (D, E: the jerk; C, D': the COP rate).
    pub u0: f64,
    /// COP-rate command: D's ẋ₀ − (z_c/g) u_0, u_0 for C and D', and for E (DESIGN §5)
    /// (COP(t_{k+1}) − p) / T, the rate to the COP the CTM predicts.
    pub cop_rate: f64,
    /// The COP predicted for t_{k+1}.
    pub next_cop: f64,
    /// Each adapted footstep's offset from its nominal position, m (0 for a step
    /// the preview did not have).
    pub offsets: [f64; ADAPTED_STEPS],
    /// Predicted COP and COM at t_{k+1..k+N}.
    pub predicted_cop: &'a [f64],
    pub predicted_com: &'a [f64],
    pub status: QpStatus,
    pub source: CommandSource,
    pub iterations: u32,
    pub solve_time: Duration,
}

/// The footstep-adapting MPC of one axis; see the module docs.
pub struct SteppingMpc {
    config: SteppingConfig,
    structure: SteppingStructure,
    qp: OcpQp,
    solver: RiccatiIpm,
    /// The formulation's measured state (its first `model_states` entries) and COP.
    x0: [f64; 4],
    /// The state and COP of the last finished tick (what its command's rate is
    /// computed from; `x0` moves on when the next tick begins).
    solved_x0: [f64; 4],
    measured_cop: f64,
    inputs: DMatrix<f64>,
    states: DMatrix<f64>,
    have_plan: bool,
    cop: Vec<f64>,
    com: Vec<f64>,
    last: Option<(QpStatus, CommandSource, u32, Duration)>,
    /// A tick begun and not finished ([`SteppingMpc::begin`]): the solver time spent
    /// on it so far and the measured COP.
    pending: Option<(Duration, f64)>,
}

impl SteppingMpc {
    pub fn new(config: SteppingConfig) -> Result<Self, MpcSetupError> {
        config.validate()?;
        let structure = SteppingStructure::new(
            config.formulation,
            config.objective,
            &config.params,
            config.pd_max,
            config.constraints,
            config.step_weight,
        )?
        .with_change_weight(config.step_change_weight);
        let qp = structure.template.clone();
        let solver = RiccatiIpm::new(&qp, config.ipm).map_err(crate::BackendSetupError::from)?;
        let dims = qp.dims;
        Ok(Self {
            config,
            inputs: DMatrix::zeros(dims.nu, dims.n),
            states: DMatrix::zeros(dims.nx, dims.n + 1),
            have_plan: false,
            cop: vec![0.0; dims.n],
            com: vec![0.0; dims.n],
            last: None,
            pending: None,
            x0: [0.0; 4],
            solved_x0: [0.0; 4],
            measured_cop: 0.0,
            structure,
            qp,
            solver,
        })
    }

    pub fn config(&self) -> &SteppingConfig {
        &self.config
    }

    pub fn horizon(&self) -> usize {
        self.config.params.n
    }

    /// The QP of the last tick.
    pub fn last_qp(&self) -> &OcpQp {
        &self.qp
    }

    /// Forgets the last plan and the solver's warm start.
    pub fn reset(&mut self) {
        self.solver.reset();
        self.have_plan = false;
        self.last = None;
        self.pending = None;
    }

    /// One control tick. Allocation-free.
    pub fn step(&mut self, m: &Measurement, preview: &SteppingPreview<'_>) -> Result<SteppingCommand<'_>, StepError> {
        let mut progress = self.begin(m, preview, u32::MAX)?;
        while progress == TickProgress::Running {
            progress = self.advance(u32::MAX);
        }
        Ok(self.command())
    }

    /// Starts a tick with at most `max_iterations` solver iterations now;
    /// [`SteppingMpc::advance`] continues it (the same QP, the same answer: a
    /// real-time loop spreads one QP over several of its ticks). A bad measurement or
    /// preview is refused before anything changes; a new `begin` abandons a tick in
    /// progress. Allocation-free.
    pub fn begin(
        &mut self,
        m: &Measurement,
        preview: &SteppingPreview<'_>,
        max_iterations: u32,
    ) -> Result<TickProgress, StepError> {
        self.validate(m, preview)?;
        let started = Instant::now();
        self.x0 = m.state_of(self.config.formulation);
        self.structure.fill(&mut self.qp, &self.x0, preview);
        self.pending = Some((Duration::ZERO, m.p));
        let progress = self.solver.start(&self.qp, max_iterations);
        Ok(self.after_slice(progress, started))
    }

    /// Continues the tick in progress for at most `max_iterations` iterations
    /// (`Ready` at once without one).
    pub fn advance(&mut self, max_iterations: u32) -> TickProgress {
        if self.pending.is_none() {
            return TickProgress::Ready;
        }
        let started = Instant::now();
        let progress = self.solver.resume(&self.qp, max_iterations);
        self.after_slice(progress, started)
    }

    /// Whether a tick is in progress (begun, not finished).
    pub fn in_progress(&self) -> bool {
        self.pending.is_some()
    }

    fn after_slice(&mut self, progress: SolveProgress, started: Instant) -> TickProgress {
        let Some((spent, p)) = self.pending.as_mut() else {
            return TickProgress::Ready;
        };
        *spent += started.elapsed();
        match progress {
            SolveProgress::Running { .. } => TickProgress::Running,
            SolveProgress::Finished(info) => {
                let (spent, p) = (*spent, *p);
                self.pending = None;
                self.finish(info, p, spent);
                TickProgress::Ready
            }
        }
    }

    /// Books a finished solve: its plan, or the shifted plan (Hold before any), and
    /// the predicted COP and COM.
    fn finish(&mut self, info: SolveInfo, p: f64, spent: Duration) {
        let started = Instant::now();
        self.measured_cop = p;
        self.solved_x0 = self.x0;
        let source = if info.status.is_optimal() {
            self.inputs.copy_from(self.solver.inputs());
            self.states.copy_from(self.solver.states());
            self.have_plan = true;
            if info.status == QpStatus::FastPath {
                CommandSource::FastPath
            } else {
                CommandSource::Solver
            }
        } else {
            self.shift_plan(p)
        };
        let n = self.horizon();
        for i in 1..=n {
            let x = self.states.column(i);
            self.cop[i - 1] = self.structure.cop_row.iter().zip(x.iter()).map(|(c, v)| c * v).sum();
            self.com[i - 1] = x[0];
        }
        self.last = Some((info.status, source, info.iterations, spent + started.elapsed()));
    }

    /// The last finished tick's command (a Hold one before the first).
    pub fn command(&self) -> SteppingCommand<'_> {
        let (status, source, iterations, solve_time) =
            self.last
                .unwrap_or((QpStatus::NotSolved, CommandSource::Hold, 0, Duration::ZERO));
        let u0 = self.inputs[(0, 0)];
        let offsets = self.structure.offset_states.map(|j| self.states[(j, 1)]);
        let next_cop = self.cop[0];
        let cop_rate = match self.config.formulation {
            Formulation::E => (next_cop - self.measured_cop) / self.config.params.dt,
            _ => self.structure.cop_rate(&self.solved_x0, u0),
        };
        SteppingCommand {
            u0,
            cop_rate,
            next_cop,
            offsets,
            predicted_cop: &self.cop,
            predicted_com: &self.com,
            status,
            source,
            iterations,
            solve_time,
        }
    }

    fn validate(&self, m: &Measurement, preview: &SteppingPreview<'_>) -> Result<(), StepError> {
        m.check()?;
        let n = self.horizon();
        Preview {
            reference: preview.reference,
            pmin: preview.pmin,
            pmax: preview.pmax,
        }
        .check(n)?;
        for (name, len) in [
            ("lower_owner", preview.lower_owner.len()),
            ("upper_owner", preview.upper_owner.len()),
        ] {
            if len != n {
                return Err(StepError::PreviewLength {
                    name,
                    expected: n,
                    got: len,
                });
            }
        }
        for (index, owner) in preview.lower_owner.iter().chain(preview.upper_owner).enumerate() {
            if let crate::SupportOwner::Step(j) = owner {
                if *j >= ADAPTED_STEPS || preview.reach[*j].is_none() {
                    return Err(StepError::BadOwner { index: index % n });
                }
            }
        }
        for (j, reach) in preview.reach.iter().enumerate() {
            if let Some((lo, up)) = reach {
                if !(lo.is_finite() && up.is_finite() && lo <= up) {
                    return Err(StepError::BadReach {
                        step: j,
                        lo: *lo,
                        up: *up,
                    });
                }
            }
        }
        if preview.reach[0].is_none() && preview.reach[1].is_some() {
            return Err(StepError::BadReach {
                step: 1,
                lo: f64::NAN,
                up: f64::NAN,
            });
        }
        Ok(())
    }

    /// Previous inputs shifted by one step (last repeated), re-predicted from x0 with
    /// the previous footstep offsets; with no previous plan, the Hold command of
    /// [`crate::CommandSource::Hold`] for the measured COP `p`, the footsteps nominal.
    fn shift_plan(&mut self, p: f64) -> CommandSource {
        let n = self.horizon();
        if !self.have_plan {
            self.inputs.fill(0.0);
            let (qp, structure, x0) = (&self.qp, &self.structure, &self.x0);
            let (formulation, dt) = (self.config.formulation, self.config.params.dt);
            let rate_row = |u| structure.cop_rate(x0, u);
            self.inputs[(0, 0)] = hold_input(formulation, dt, qp, &structure.cop_row, rate_row, p);
            CondensedOcp::rollout(&self.qp, &self.inputs, &mut self.states);
            return CommandSource::Hold;
        }
        let offsets = self.structure.offset_states.map(|j| self.states[(j, 1)]);
        for k in 0..n - 1 {
            self.inputs[(0, k)] = self.inputs[(0, k + 1)];
        }
        for (j, offset) in offsets.iter().enumerate().take(ADAPTED_STEPS) {
            self.inputs[(1 + j, 0)] = *offset;
        }
        CondensedOcp::rollout(&self.qp, &self.inputs, &mut self.states);
        CommandSource::ShiftedPlan
    }
}
