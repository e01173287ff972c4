"""Result records: dicts whose keys are also attributes, with a short ``repr``.

Every result poise returns (``Mpc.step``'s command, ``WholeBodyController.solve``'s
solution, ``run``'s and ``walk``'s traces, ...) is one of these classes. They are
``dict`` subclasses, so ``cmd["u0"]``, ``**cmd``, ``json`` and ``pandas`` keep working,
and ``cmd.u0`` reads the same entry. The ``repr`` lists the fields with arrays shown by
shape, so a result printed at the prompt stays one screen long. The annotations
below are the fields each record holds (the native module fills them).
"""

from __future__ import annotations

from typing import Any, Literal, Optional

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]

_SHORT_ARRAY = 6


def _short(value: Any) -> str:
    if isinstance(value, np.ndarray):
        if value.size <= _SHORT_ARRAY and value.ndim <= 1:
            return "[" + ", ".join(f"{x:.4g}" for x in value.tolist()) + "]"
        return f"array(shape={value.shape}, dtype={value.dtype})"
    if isinstance(value, float):
        return f"{value:.6g}"
    if isinstance(value, Record):
        return f"{type(value).__name__}(...)"
    if isinstance(value, dict):
        return "{" + ", ".join(repr(k) for k in value) + "}"
    if isinstance(value, (list, tuple)) and len(value) > _SHORT_ARRAY:
        return f"[{len(value)} items]"
    return repr(value)


class Record(dict):
    """A result: a ``dict`` whose keys are also read as attributes."""

    __slots__ = ()

    def __getattr__(self, name: str) -> Any:
        try:
            return self[name]
        except KeyError:
            raise AttributeError(f"{type(self).__name__} has no field {name!r} (fields: {', '.join(self)})") from None

    def __dir__(self) -> list[str]:
        return sorted({*super().__dir__(), *(k for k in self if isinstance(k, str) and k.isidentifier())})

    def __repr__(self) -> str:
        fields = ", ".join(f"{k}={_short(v)}" for k, v in self.items())
        return f"{type(self).__name__}({fields})"

    def to_dict(self) -> dict[str, Any]:
        """A plain ``dict`` copy, nested records too."""
        return {k: v.to_dict() if isinstance(v, Record) else v for k, v in self.items()}


# --- the LIPM MPC -----------------------------------------------------------------


class MpcCommand(Record):
    """One ``Mpc.step``: the first input, the prediction and the solver's account."""

    __slots__ = ()
    u0: float
    cop_rate: float
    next_cop: float
    predicted_cop: FloatArray
    predicted_com: FloatArray
    inputs: FloatArray
    status: Literal[
        "solved", "fast_path", "max_iterations", "primal_infeasible", "dual_infeasible", "numerical_error", "not_solved"
    ]
    source: Literal["fast_path", "solver", "soft_fallback", "shifted_plan", "hold"]
    iterations: int
    solve_time_s: float
    primal_residual: float


class CondensedQp(Record):
    """The last tick's QP, min ½ UᵀHU + fᵀU s.t. G U ≤ b (``Mpc.condensed_qp``)."""

    __slots__ = ()
    H: FloatArray
    f: FloatArray
    G: FloatArray
    b: FloatArray
    slack_weights: FloatArray
    slack_of_side: list[int]


class StageQp(Record):
    """The last tick's stage-wise QP, every ``OcpQp`` field (``Mpc.stage_qp``)."""

    __slots__ = ()


class WalkTimeline(Record):
    """The walk-10s footstep pattern sampled on the MPC grid (``walk_timeline``)."""

    __slots__ = ()
    t: FloatArray
    pref: FloatArray
    pmin: FloatArray
    pmax: FloatArray
    cp_ref: FloatArray


class Plan(Record):
    """One long-horizon QP over a footstep plan (``poise.plan``)."""

    __slots__ = ()
    n: int
    status: str
    iterations: int
    setup_time_s: float
    solve_time_s: float
    max_zmp_violation: float
    rms_cop_error: float
    t: FloatArray
    com: FloatArray
    com_velocity: FloatArray
    cop: FloatArray
    cop_rate: FloatArray
    pref: FloatArray
    pmin: FloatArray
    pmax: FloatArray
    cp: FloatArray


class Analysis(Record):
    """One cell of the numerical study, Table II (``poise.analyze``)."""

    __slots__ = ()
    formulation: str
    output: Literal["cop", "cp"]
    horizon_s: float
    n: int
    cn: float
    ev: float
    past_inv_eps: bool
    bt_last_row: FloatArray


# --- closed loops -----------------------------------------------------------------


class Fall(Record):
    """When and why a run failed."""

    __slots__ = ()
    time: float
    kind: str
    """``cop_outside_support``, ``qp_not_solved``, ``diverged``, ``controller`` (LIPM);
    ``pelvis_low``, ``non_foot_contact``, ``foot_slip``, ``wbc_unsolved``, ``plant`` (walks)."""
    reason: str


class Percentiles(Record):
    """Median, p99 and max of a timing, µs."""

    __slots__ = ()
    median: float
    p99: float
    max: float


class AxisTrace(Record):
    """One axis of a closed-loop LIPM run, one entry per tick."""

    __slots__ = ()
    x: FloatArray
    xd: FloatArray
    xdd: FloatArray
    p: FloatArray
    cp: FloatArray
    pref: FloatArray
    cp_ref: FloatArray
    pmin: FloatArray
    pmax: FloatArray
    a_ext: FloatArray
    cop_rate_cmd: FloatArray
    cop_rate_applied: FloatArray
    next_cop: FloatArray
    solve_time_us: FloatArray
    iterations: FloatArray
    status: list[str]
    source: list[str]


class Axes(Record):
    """A closed-loop run's axes: ``x`` and, in 2-D scenarios, ``y``."""

    __slots__ = ()
    x: AxisTrace
    y: AxisTrace


class RunResult(Record):
    """A closed-loop LIPM run (``poise.run``)."""

    __slots__ = ()
    survived: bool
    outcome: Literal["survived", "failed", "interrupted"]
    failure: Optional[Fall]
    saturated_ticks: int
    unsolved_ticks: int
    max_sp_usage: float
    tick_time_us: Percentiles
    t: FloatArray
    axes: Axes


class TickTimes(Record):
    """A walk's tick times per stage, µs."""

    __slots__ = ()
    mpc: Percentiles
    wbc: Percentiles
    controller: Percentiles
    plant: Percentiles


class Landings(Record):
    """Where each foot landed against its plan, one entry per landing."""

    __slots__ = ()
    foot: FloatArray
    time: FloatArray
    planned: FloatArray
    reached: FloatArray
    error: FloatArray


class LogSummary(Record):
    """What a finished MCAP log holds."""

    __slots__ = ()
    path: str
    records: int
    dropped: int
    bytes: int


class WalkResult(Record):
    """A G1 walk on the multibody plant (``poise.walk``)."""

    __slots__ = ()
    survived: bool
    failure: Optional[Fall]
    duration: float
    distance: float
    cop_margin_used: float
    cop_margin_p95: float
    max_foot_slip: float
    real_time_factor: float
    tick_time_us: TickTimes
    landings: Landings
    t: FloatArray
    com: FloatArray
    com_velocity: FloatArray
    cop: FloatArray
    cop_cmd: FloatArray
    cp: FloatArray
    pref: FloatArray
    pmin: FloatArray
    pmax: FloatArray
    pelvis_height: FloatArray
    support_usage: FloatArray
    stance: FloatArray
    footstep_offsets: FloatArray


# --- whole body ---------------------------------------------------------------------


class TaskErrors(Record):
    """The whole-body QP's task errors after the solve."""

    __slots__ = ()
    com_acc: FloatArray
    """Achieved minus desired COM acceleration (3; desired includes the PD term)."""
    swing: FloatArray
    """Swing-foot acceleration error norm per foot (2; 0 for a stance foot)."""
    cop: FloatArray
    """COP minus reference per foot (2 × 2; 0 without a reference or contact)."""
    posture: float
    base_orientation: float


class WbcSolution(Record):
    """One whole-body QP solve (``WholeBodyController.solve``)."""

    __slots__ = ()
    tau: FloatArray
    """Actuated torques (na = nv - 6), in dof order."""
    qdd: FloatArray
    """Joint accelerations (nv); ``M qdd + h = [0; tau] + Σ J_footᵀ wrench``."""
    forces: FloatArray
    """Corner forces (2 feet × 4 corners × 3), world axes."""
    wrench: FloatArray
    """Per foot (2 × 6) at the sole frame origin, world axes, [force; torque]."""
    cop: FloatArray
    """Centre of pressure per foot (2 × 3), NaN without contact."""
    contacts: Literal["both", "left", "right"]
    status: Literal[
        "solved", "almost_solved", "max_iterations", "primal_infeasible", "dual_infeasible", "numerical_error", "not_solved"
    ]
    fallback: bool
    """True when the safe output (qdd = 0, gravity compensation) replaced a failed solve."""
    iterations: int
    solve_time: float
    """The QP solver's time, s."""
    errors: TaskErrors


class JointCommand(Record):
    """One walking-controller tick: torques and the joint PD targets and gains."""

    __slots__ = ()
    tau: FloatArray
    q_des: FloatArray
    v_des: FloatArray
    kp: FloatArray
    kd: FloatArray


class PlantState(Record):
    """The multibody plant's state (``MultibodyPlant.state``), Pinocchio's layout."""

    __slots__ = ()
    t: float
    q: FloatArray
    v: FloatArray
    com: FloatArray
    com_velocity: FloatArray
    com_acceleration: FloatArray
    cop: Optional[FloatArray]
    foot_cops: list[Optional[FloatArray]]
    non_foot_contact: bool


class Contacts(Record):
    """The plant's contact points (``MultibodyPlant.contacts``), one row per point."""

    __slots__ = ()
    position: FloatArray
    force: FloatArray
    normal_force: FloatArray
    depth: FloatArray
    in_contact: list[bool]
    sliding: list[bool]
    foot: list[int]
    """The foot a point belongs to, -1 for a non-foot point."""


class ContactParams(Record):
    """The plant's contact model (``MultibodyPlant.contact_params``)."""

    __slots__ = ()
    stiffness: float
    damping: float
    tangential_stiffness: float
    tangential_damping: float
    mu: float


__all__ = [
    "Record",
    "MpcCommand",
    "CondensedQp",
    "StageQp",
    "WalkTimeline",
    "Plan",
    "Analysis",
    "Fall",
    "Percentiles",
    "AxisTrace",
    "Axes",
    "RunResult",
    "TickTimes",
    "Landings",
    "LogSummary",
    "WalkResult",
    "TaskErrors",
    "WbcSolution",
    "JointCommand",
    "PlantState",
    "Contacts",
    "ContactParams",
]
