//! The fixed-size messages between the plant and controller processes (DESIGN §8).
//!
//! Every type is `#[repr(C)]`, `Copy`, has no pointers and no implicit padding
//! (explicit `_pad` fields instead), so that any language can read it from shared
//! memory with the layout in `crates/ipc/LAYOUT.md`; `tests/layout.rs` checks
//! every offset there. All integers and floats are native-endian (little-endian on
//! every platform we run on). The iceoryx2 type names (`#[type_name]`) are stable
//! strings, not Rust paths, so that Python's `iceoryx2` can open the services.

use iceoryx2::prelude::ZeroCopySend;
use poise_mpc_core::{CommandSource, QpStatus};
use poise_sim::lipm_fallback::PLAN_TICKS;

/// Axes a message carries (x, y), as the LIPM runner has.
pub const MAX_AXES: usize = 2;
/// Capacity of q and v in [`PlantState`] and of the joint torques in
/// [`ControllerCommand`]: the multibody plant's G1 has nq = 36, nv = 35.
pub const MAX_DOF: usize = 64;

/// [`PlantState::flags`]: the run is going on.
pub const STATE_RUNNING: u32 = 1;
/// [`PlantState::flags`]: the run ended with this state (no answer expected).
pub const STATE_END: u32 = 1 << 1;
/// [`PlantState::flags`]: the plant lost its controller and applied the fallback
/// (zero COP rate) at least once in this run.
pub const STATE_FALLBACK_SEEN: u32 = 1 << 2;

/// One axis of the LIPM state the controller measures (DESIGN §5).
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
pub struct AxisState {
    /// COM position, m.
    pub x: f64,
    /// COM velocity, m/s.
    pub xd: f64,
    /// Real COM acceleration w² (x − p*) + a_ext, m/s².
    pub xdd: f64,
    /// Real COP p*, m.
    pub p: f64,
}

/// The plant's state at one control tick, published on `poise/<ns>/state`.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("poise::PlantState")]
#[repr(C)]
pub struct PlantState {
    /// Identifies one plant run; a command must echo it.
    pub run_id: u64,
    /// Message counter of this run, from 1, strictly increasing.
    pub seq: u64,
    /// Control tick k (t = k T).
    pub tick: u64,
    /// Simulated time t_k, s.
    pub t: f64,
    /// CLOCK_MONOTONIC when the state was published, ns (for latency).
    pub sent_ns: u64,
    /// `STATE_*` bits.
    pub flags: u32,
    /// Axes in use in `axes`, 1..=MAX_AXES.
    pub axis_count: u32,
    pub axes: [AxisState; MAX_AXES],
    /// Entries of `q` in use (0 for the LIPM plant).
    pub nq: u32,
    /// Entries of `v` in use (0 for the LIPM plant).
    pub nv: u32,
    /// Multibody configuration (DESIGN §7 conventions), room for later work.
    pub q: [f64; MAX_DOF],
    /// Multibody velocity.
    pub v: [f64; MAX_DOF],
}

impl Default for PlantState {
    fn default() -> Self {
        Self {
            run_id: 0,
            seq: 0,
            tick: 0,
            t: 0.0,
            sent_ns: 0,
            flags: 0,
            axis_count: 0,
            axes: [AxisState::default(); MAX_AXES],
            nq: 0,
            nv: 0,
            q: [0.0; MAX_DOF],
            v: [0.0; MAX_DOF],
        }
    }
}

/// [`ControllerCommand::status`]: every axis's command is valid.
pub const COMMAND_OK: u32 = 0;
/// [`ControllerCommand::status`]: the controller could not compute a command
/// (its MPC rejected the measurement); the plant applies its fallback.
pub const COMMAND_FAILED: u32 = 1;

/// One axis of the controller's answer.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
pub struct AxisCommand {
    /// COP-rate command pd_cmd before the actuator saturates it, m/s.
    pub cop_rate: f64,
    /// The MPC's first input u_0.
    pub u0: f64,
    /// The COP the MPC predicts for t_{k+1}, m.
    pub next_cop: f64,
    /// Solver wall time, µs.
    pub solve_time_us: f64,
    /// [`QpStatus`] as [`qp_status_code`].
    pub qp_status: u32,
    /// [`CommandSource`] as [`source_code`].
    pub source: u32,
    /// Solver iterations.
    pub iterations: u32,
    /// Entries of `plan_cop` in use (0: no plan, as after a hold).
    pub plan_len: u32,
    /// The COP the MPC predicts for t_{k+1}, …, t_{k+plan_len}, m: what the plant
    /// continues if this controller is lost ([`poise_sim::LossFallback`]).
    pub plan_cop: [f64; PLAN_TICKS],
}

/// The controller's answer to one [`PlantState`], written to the blackboard
/// `poise/<ns>/command` (key 0).
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("poise::ControllerCommand")]
#[repr(C)]
pub struct ControllerCommand {
    /// The `run_id` of the state answered.
    pub run_id: u64,
    /// The `seq` of the state answered.
    pub seq: u64,
    /// The `tick` of the state answered.
    pub tick: u64,
    /// Controller time from receiving the state to writing this, ns.
    pub compute_ns: u64,
    /// `COMMAND_*`.
    pub status: u32,
    /// Axes in use in `axes`; must equal the state's.
    pub axis_count: u32,
    pub axes: [AxisCommand; MAX_AXES],
    /// Entries of `tau` in use (0 for the LIPM controller).
    pub tau_count: u32,
    pub _pad: u32,
    /// Joint torques, N m, room for the whole-body controller.
    pub tau: [f64; MAX_DOF],
}

impl Default for ControllerCommand {
    fn default() -> Self {
        Self {
            run_id: 0,
            seq: 0,
            tick: 0,
            compute_ns: 0,
            status: COMMAND_OK,
            axis_count: 0,
            axes: [AxisCommand::default(); MAX_AXES],
            tau_count: 0,
            _pad: 0,
            tau: [0.0; MAX_DOF],
        }
    }
}

/// [`Heartbeat::role`] of the plant.
pub const ROLE_PLANT: u32 = 1;
/// [`Heartbeat::role`] of the controller.
pub const ROLE_CONTROLLER: u32 = 2;

/// Sign of life, published on `poise/<ns>/heartbeat` by both processes at least
/// every [`crate::HEARTBEAT_PERIOD`] while they wait, for watchers (the Python
/// example) and for diagnosing a live but stalled peer. Death itself is detected
/// by iceoryx2's node monitoring (see `watchdog`), which needs no message.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("poise::Heartbeat")]
#[repr(C)]
pub struct Heartbeat {
    /// `ROLE_*`.
    pub role: u32,
    /// Process id of the sender.
    pub pid: u32,
    /// Heartbeats sent by this process, from 1.
    pub counter: u64,
    /// CLOCK_MONOTONIC of the sender, ns.
    pub monotonic_ns: u64,
    /// The last state seq the sender published (plant) or answered (controller).
    pub last_seq: u64,
}

/// [`HumanoidState::flags`]: the plant lost its controller and applies the
/// robot's safe hold (`poise_humanoid::SafeHold`). A controller that answers a
/// state so flagged takes the robot back (it joins standing).
pub const STATE_HOLD: u32 = 1 << 3;

/// The multibody plant's robot state at one control tick (1 kHz), published on
/// `poise/<ns>/state` by `poise plant --robot ...` (DESIGN §8, §12). The sizes in
/// use are the robot's, sent with every state and checked by the controller
/// against its model.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("poise::HumanoidState")]
#[repr(C)]
pub struct HumanoidState {
    /// Identifies one plant run; a command must echo it.
    pub run_id: u64,
    /// Message counter of this run, from 1, strictly increasing.
    pub seq: u64,
    /// Control tick k (t = k × 1 ms).
    pub tick: u64,
    /// Time since the controller took over, s (the controller's clock).
    pub t: f64,
    /// CLOCK_MONOTONIC when the state was published, ns.
    pub sent_ns: u64,
    /// `STATE_*` bits.
    pub flags: u32,
    /// Entries of `q` in use (the robot's nq).
    pub nq: u32,
    /// Entries of `v` in use (the robot's nv).
    pub nv: u32,
    /// Actuated joints (the robot's na = nv − 6): the command must have as many.
    pub na: u32,
    /// The walk the run commands, read by the controller from the run's first
    /// state: steps straight along +x (0: stand) ...
    pub steps: u32,
    pub _pad: u32,
    /// ... of this length, m.
    pub step_length: f64,
    /// The ground's wrench on each foot about its frame's origin, in that frame,
    /// `[force; torque]` (N, N m), as `MultibodyPlant::foot_wrench` gives it.
    pub foot_wrenches: [[f64; 6]; 2],
    /// Configuration, Pinocchio layout (x, y, z, qx, qy, qz, qw, joints).
    pub q: [f64; MAX_DOF],
    /// Velocity, Pinocchio layout (base linear and angular in the base frame, joints).
    pub v: [f64; MAX_DOF],
    /// The standing posture (nq entries): the plant's settled q when the
    /// controller took over, the same in every state of a run. The run's first
    /// controller stands on it (its q then equals this); a controller that joins
    /// later builds on it.
    pub standing: [f64; MAX_DOF],
}

impl Default for HumanoidState {
    fn default() -> Self {
        Self {
            run_id: 0,
            seq: 0,
            tick: 0,
            t: 0.0,
            sent_ns: 0,
            flags: 0,
            nq: 0,
            nv: 0,
            na: 0,
            steps: 0,
            _pad: 0,
            step_length: 0.0,
            foot_wrenches: [[0.0; 6]; 2],
            q: [0.0; MAX_DOF],
            v: [0.0; MAX_DOF],
            standing: [0.0; MAX_DOF],
        }
    }
}

/// [`HumanoidCommand::flags`]: the controller's left foot (foot 0) is in stance.
pub const COMMAND_STANCE_LEFT: u32 = 1;
/// [`HumanoidCommand::flags`]: the controller's right foot (foot 1) is in stance.
pub const COMMAND_STANCE_RIGHT: u32 = 1 << 1;
/// [`HumanoidCommand::flags`]: the WBC QP of this tick was not solved (the
/// plant's failure rule counts consecutive ones, DESIGN §11).
pub const COMMAND_WBC_UNSOLVED: u32 = 1 << 2;

/// The walking controller's answer to one [`HumanoidState`] (DESIGN §12's joint
/// command), written to the blackboard `poise/<ns>/command` (key 0). Every
/// per-joint array has `na` entries in use, in the model's actuated order.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("poise::HumanoidCommand")]
#[repr(C)]
pub struct HumanoidCommand {
    /// The `run_id` of the state answered.
    pub run_id: u64,
    /// The `seq` of the state answered.
    pub seq: u64,
    /// The `tick` of the state answered.
    pub tick: u64,
    /// Controller time from receiving the state to writing this, ns.
    pub compute_ns: u64,
    /// `COMMAND_*` status (`COMMAND_FAILED`: no command; the plant ends the run).
    pub status: u32,
    /// Actuated joints in use; must equal the state's `na`.
    pub na: u32,
    /// `COMMAND_STANCE_*` and `COMMAND_WBC_UNSOLVED` bits.
    pub flags: u32,
    pub _pad: u32,
    /// Joint torques (feed-forward), N m.
    pub tau: [f64; MAX_DOF],
    /// Desired joint positions, rad.
    pub q_des: [f64; MAX_DOF],
    /// Desired joint velocities, rad/s.
    pub v_des: [f64; MAX_DOF],
    /// Joint stiffness, N m/rad (0: torque only).
    pub kp: [f64; MAX_DOF],
    /// Joint damping, N m s/rad.
    pub kd: [f64; MAX_DOF],
}

impl Default for HumanoidCommand {
    fn default() -> Self {
        Self {
            run_id: 0,
            seq: 0,
            tick: 0,
            compute_ns: 0,
            status: COMMAND_OK,
            na: 0,
            flags: 0,
            _pad: 0,
            tau: [0.0; MAX_DOF],
            q_des: [0.0; MAX_DOF],
            v_des: [0.0; MAX_DOF],
            kp: [0.0; MAX_DOF],
            kd: [0.0; MAX_DOF],
        }
    }
}

/// What the endpoints need of a state message: its stamp and its own checks.
/// Implemented by [`PlantState`] (the LIPM pair) and [`HumanoidState`].
pub trait StateMessage: std::fmt::Debug + Copy + Default + ZeroCopySend + 'static {
    fn run_id(&self) -> u64;
    fn seq(&self) -> u64;
    fn tick(&self) -> u64;
    /// Stamps the run id, the seq and the send time, as the plant publishes it.
    fn stamp(&mut self, run_id: u64, seq: u64, sent_ns: u64);
    /// Counts in range and every value in use finite (the sequence is judged by
    /// [`crate::watchdog::SeqGuard`]).
    fn validate(&self) -> Result<(), Invalid>;
}

/// What the endpoints need of a command message: its echo of the state and its
/// checks against `expected`, the count the answered state asks for (the LIPM
/// axis count, the robot's actuated joints).
pub trait CommandMessage: std::fmt::Debug + Copy + Default + ZeroCopySend + 'static {
    fn run_id(&self) -> u64;
    fn seq(&self) -> u64;
    fn validate(&self, expected: u32) -> Result<(), Invalid>;
}

/// The message traits of a state and a command type: their header fields and their
/// own `validate`.
macro_rules! message_traits {
    ($state:ty, $command:ty) => {
        impl StateMessage for $state {
            fn run_id(&self) -> u64 {
                self.run_id
            }
            fn seq(&self) -> u64 {
                self.seq
            }
            fn tick(&self) -> u64 {
                self.tick
            }
            fn stamp(&mut self, run_id: u64, seq: u64, sent_ns: u64) {
                (self.run_id, self.seq, self.sent_ns) = (run_id, seq, sent_ns);
            }
            fn validate(&self) -> Result<(), Invalid> {
                <$state>::validate(self)
            }
        }

        impl CommandMessage for $command {
            fn run_id(&self) -> u64 {
                self.run_id
            }
            fn seq(&self) -> u64 {
                self.seq
            }
            fn validate(&self, expected: u32) -> Result<(), Invalid> {
                <$command>::validate(self, expected)
            }
        }
    };
}

message_traits!(PlantState, ControllerCommand);

impl HumanoidState {
    /// Counts in range (nq, nv ≤ `MAX_DOF`, na ≤ nv) and every value in use finite.
    pub fn validate(&self) -> Result<(), Invalid> {
        check_count("nq", self.nq, 1, MAX_DOF as u32)?;
        check_count("nv", self.nv, 1, MAX_DOF as u32)?;
        check_count("na", self.na, 0, self.nv)?;
        if !self.t.is_finite() {
            return Err(Invalid::NonFinite("t"));
        }
        if !self.step_length.is_finite() {
            return Err(Invalid::NonFinite("step_length"));
        }
        if !self.foot_wrenches.iter().all(|w| all_finite(w)) {
            return Err(Invalid::NonFinite("foot_wrenches"));
        }
        if !all_finite(&self.q[..self.nq as usize]) {
            return Err(Invalid::NonFinite("q"));
        }
        if !all_finite(&self.v[..self.nv as usize]) {
            return Err(Invalid::NonFinite("v"));
        }
        if !all_finite(&self.standing[..self.nq as usize]) {
            return Err(Invalid::NonFinite("standing"));
        }
        Ok(())
    }

    /// The sizes match a model of `nq`, `nv` and `na` (checked by the controller
    /// against its robot).
    pub fn check_sizes(&self, nq: usize, nv: usize, na: usize) -> Result<(), Invalid> {
        for (field, got, expected) in [("nq", self.nq, nq), ("nv", self.nv, nv), ("na", self.na, na)] {
            if got as usize != expected {
                return Err(Invalid::SizeMismatch {
                    field,
                    got,
                    expected: expected as u32,
                });
            }
        }
        Ok(())
    }
}

impl HumanoidCommand {
    /// The controller's stance flags as `[left, right]`.
    pub fn stance(&self) -> [bool; 2] {
        [
            self.flags & COMMAND_STANCE_LEFT != 0,
            self.flags & COMMAND_STANCE_RIGHT != 0,
        ]
    }

    /// A known status, `na` equal to the state's (`expected_na`), and every value
    /// in use finite.
    pub fn validate(&self, expected_na: u32) -> Result<(), Invalid> {
        check_count("na", self.na, 0, MAX_DOF as u32)?;
        if self.na != expected_na {
            return Err(Invalid::SizeMismatch {
                field: "na",
                got: self.na,
                expected: expected_na,
            });
        }
        if self.status > COMMAND_FAILED {
            return Err(Invalid::BadStatus(self.status));
        }
        let n = self.na as usize;
        for (name, a) in [
            ("tau", &self.tau),
            ("q_des", &self.q_des),
            ("v_des", &self.v_des),
            ("kp", &self.kp),
            ("kd", &self.kd),
        ] {
            if !all_finite(&a[..n]) {
                return Err(Invalid::NonFinite(name));
            }
        }
        Ok(())
    }
}

message_traits!(HumanoidState, HumanoidCommand);

/// Why a message was rejected (DESIGN §9: bad input is a typed error, never acted on).
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum Invalid {
    #[error("non-finite value in `{0}`")]
    NonFinite(&'static str),
    #[error("`{field}` is {got}, the limit is {max}")]
    BadCount { field: &'static str, got: u32, max: u32 },
    #[error("axis count {got} does not match the state's {expected}")]
    AxisMismatch { got: u32, expected: u32 },
    #[error("sequence {got} after {last}: not newer")]
    StaleSequence { got: u64, last: u64 },
    #[error("unknown status code {0}")]
    BadStatus(u32),
    /// A size differs from the peer's model (the robots of the two processes differ).
    #[error("`{field}` is {got}, the model has {expected}")]
    SizeMismatch {
        field: &'static str,
        got: u32,
        expected: u32,
    },
}

fn check_count(field: &'static str, got: u32, min: u32, max: u32) -> Result<(), Invalid> {
    if got < min || got > max {
        return Err(Invalid::BadCount { field, got, max });
    }
    Ok(())
}

fn all_finite(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite())
}

impl PlantState {
    /// The axes in use.
    pub fn axes(&self) -> &[AxisState] {
        &self.axes[..(self.axis_count as usize).min(MAX_AXES)]
    }

    /// Counts in range and every value in use finite. The sequence is judged
    /// separately ([`crate::watchdog::SeqGuard`]), since it needs history.
    pub fn validate(&self) -> Result<(), Invalid> {
        check_count("axis_count", self.axis_count, 1, MAX_AXES as u32)?;
        check_count("nq", self.nq, 0, MAX_DOF as u32)?;
        check_count("nv", self.nv, 0, MAX_DOF as u32)?;
        if !self.t.is_finite() {
            return Err(Invalid::NonFinite("t"));
        }
        for a in self.axes() {
            if !all_finite(&[a.x, a.xd, a.xdd, a.p]) {
                return Err(Invalid::NonFinite("axes"));
            }
        }
        if !all_finite(&self.q[..self.nq as usize]) {
            return Err(Invalid::NonFinite("q"));
        }
        if !all_finite(&self.v[..self.nv as usize]) {
            return Err(Invalid::NonFinite("v"));
        }
        Ok(())
    }
}

impl ControllerCommand {
    /// The axes in use.
    pub fn axes(&self) -> &[AxisCommand] {
        &self.axes[..(self.axis_count as usize).min(MAX_AXES)]
    }

    /// Counts in range, a known status, every value in use finite, and as many
    /// axes as the state answered (`expected_axes`).
    pub fn validate(&self, expected_axes: u32) -> Result<(), Invalid> {
        check_count("axis_count", self.axis_count, 1, MAX_AXES as u32)?;
        if self.axis_count != expected_axes {
            return Err(Invalid::AxisMismatch {
                got: self.axis_count,
                expected: expected_axes,
            });
        }
        check_count("tau_count", self.tau_count, 0, MAX_DOF as u32)?;
        if self.status > COMMAND_FAILED {
            return Err(Invalid::BadStatus(self.status));
        }
        for a in self.axes() {
            if !all_finite(&[a.cop_rate, a.u0, a.next_cop, a.solve_time_us]) {
                return Err(Invalid::NonFinite("axes"));
            }
            check_count("plan_len", a.plan_len, 0, PLAN_TICKS as u32)?;
            if !all_finite(&a.plan_cop[..a.plan_len as usize]) {
                return Err(Invalid::NonFinite("plan_cop"));
            }
        }
        if !all_finite(&self.tau[..self.tau_count as usize]) {
            return Err(Invalid::NonFinite("tau"));
        }
        Ok(())
    }
}

const QP_STATUSES: [QpStatus; 7] = [
    QpStatus::Solved,
    QpStatus::FastPath,
    QpStatus::MaxIterations,
    QpStatus::PrimalInfeasible,
    QpStatus::DualInfeasible,
    QpStatus::NumericalError,
    QpStatus::NotSolved,
];

const SOURCES: [CommandSource; 5] = [
    CommandSource::FastPath,
    CommandSource::Solver,
    CommandSource::SoftFallback,
    CommandSource::ShiftedPlan,
    CommandSource::Hold,
];

/// The wire code of a QP status: its index in LAYOUT.md's table (0 = solved).
pub fn qp_status_code(s: QpStatus) -> u32 {
    QP_STATUSES
        .iter()
        .position(|&x| x == s)
        .unwrap_or(QP_STATUSES.len() - 1) as u32
}

/// The QP status of a wire code; unknown codes read as `NotSolved`.
pub fn qp_status_from_code(code: u32) -> QpStatus {
    QP_STATUSES.get(code as usize).copied().unwrap_or(QpStatus::NotSolved)
}

/// The wire code of a command source: its index in LAYOUT.md's table (0 = fast path).
pub fn source_code(s: CommandSource) -> u32 {
    SOURCES.iter().position(|&x| x == s).unwrap_or(SOURCES.len() - 1) as u32
}

/// The command source of a wire code; unknown codes read as `Hold`.
pub fn source_from_code(code: u32) -> CommandSource {
    SOURCES.get(code as usize).copied().unwrap_or(CommandSource::Hold)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn state() -> PlantState {
        PlantState {
            axis_count: 1,
            ..PlantState::default()
        }
    }

    fn command() -> ControllerCommand {
        ControllerCommand {
            axis_count: 1,
            ..ControllerCommand::default()
        }
    }

    #[test]
    fn valid_messages_pass() {
        assert_eq!(state().validate(), Ok(()));
        assert_eq!(command().validate(1), Ok(()));
    }

    #[test]
    fn bad_states_are_typed_errors() {
        let mut s = state();
        s.axes[0].xd = f64::NAN;
        assert_eq!(s.validate(), Err(Invalid::NonFinite("axes")));
        // A NaN in an unused slot does not matter.
        let mut s = state();
        s.axes[1].x = f64::NAN;
        s.q[0] = f64::INFINITY;
        assert_eq!(s.validate(), Ok(()));
        s.nq = 1;
        assert_eq!(s.validate(), Err(Invalid::NonFinite("q")));
        let mut s = state();
        s.axis_count = 3;
        assert!(matches!(
            s.validate(),
            Err(Invalid::BadCount {
                field: "axis_count",
                ..
            })
        ));
        s.axis_count = 0;
        assert!(matches!(
            s.validate(),
            Err(Invalid::BadCount {
                field: "axis_count",
                ..
            })
        ));
        let mut s = state();
        s.nv = MAX_DOF as u32 + 1;
        assert!(matches!(s.validate(), Err(Invalid::BadCount { field: "nv", .. })));
        let mut s = state();
        s.t = f64::NEG_INFINITY;
        assert_eq!(s.validate(), Err(Invalid::NonFinite("t")));
    }

    #[test]
    fn bad_commands_are_typed_errors() {
        let mut c = command();
        c.axes[0].cop_rate = f64::INFINITY;
        assert_eq!(c.validate(1), Err(Invalid::NonFinite("axes")));
        let c = command();
        assert_eq!(c.validate(2), Err(Invalid::AxisMismatch { got: 1, expected: 2 }));
        let mut c = command();
        c.tau_count = 65;
        assert!(matches!(
            c.validate(1),
            Err(Invalid::BadCount { field: "tau_count", .. })
        ));
        let mut c = command();
        c.status = 7;
        assert_eq!(c.validate(1), Err(Invalid::BadStatus(7)));
    }

    #[test]
    fn humanoid_messages_check_sizes_and_values() {
        let s = HumanoidState {
            nq: 36,
            nv: 35,
            na: 29,
            ..HumanoidState::default()
        };
        assert_eq!(s.validate(), Ok(()));
        assert_eq!(s.check_sizes(36, 35, 29), Ok(()));
        assert_eq!(
            s.check_sizes(36, 35, 23),
            Err(Invalid::SizeMismatch {
                field: "na",
                got: 29,
                expected: 23
            })
        );
        let mut bad = s;
        bad.na = 36;
        assert!(matches!(bad.validate(), Err(Invalid::BadCount { field: "na", .. })));
        let mut bad = s;
        bad.foot_wrenches[1][4] = f64::NAN;
        assert_eq!(bad.validate(), Err(Invalid::NonFinite("foot_wrenches")));
        let mut bad = s;
        bad.v[34] = f64::INFINITY;
        assert_eq!(bad.validate(), Err(Invalid::NonFinite("v")));

        let c = HumanoidCommand {
            na: 29,
            ..HumanoidCommand::default()
        };
        assert_eq!(c.validate(29), Ok(()));
        assert_eq!(
            c.validate(23),
            Err(Invalid::SizeMismatch {
                field: "na",
                got: 29,
                expected: 23
            })
        );
        let mut bad = c;
        bad.kd[28] = f64::NAN;
        assert_eq!(bad.validate(29), Err(Invalid::NonFinite("kd")));
        // An unused slot does not matter.
        let mut fine = c;
        fine.tau[29] = f64::NAN;
        assert_eq!(fine.validate(29), Ok(()));
        let mut bad = c;
        bad.status = 9;
        assert_eq!(bad.validate(29), Err(Invalid::BadStatus(9)));
        let stance = HumanoidCommand {
            flags: COMMAND_STANCE_RIGHT | COMMAND_WBC_UNSOLVED,
            ..c
        };
        assert_eq!(stance.stance(), [false, true]);
    }

    #[test]
    fn status_codes_round_trip() {
        for s in QP_STATUSES {
            assert_eq!(qp_status_from_code(qp_status_code(s)), s);
        }
        for s in SOURCES {
            assert_eq!(source_from_code(source_code(s)), s);
        }
        assert_eq!(qp_status_code(QpStatus::Solved), 0);
        assert_eq!(qp_status_from_code(99), QpStatus::NotSolved);
    }
}
