"""Type stubs of the native module ``poise._poise``."""

import os
from typing import Any, Final, Literal, Sequence, TypedDict, Union

import numpy as np
import numpy.typing as npt

from ._records import (
    Analysis,
    CondensedQp,
    ContactParams,
    Contacts,
    JointCommand,
    LogSummary,
    MpcCommand,
    Plan,
    PlantState,
    RunResult,
    StageQp,
    WalkResult,
    WalkTimeline,
    WbcSolution,
)

__version__: Final[str]
INV_EPS: Final[float]
"""1/eps of float64; a condition number past it leaves no correct digit."""

class PoiseError(Exception):
    """Base class of every error raised by poise."""

class ConfigError(PoiseError, ValueError):
    """Invalid parameters or configuration."""

class ModelError(PoiseError, ValueError):
    """A request the chosen model cannot answer (e.g. the COP of A or B), or bad
    input to a rigid-body algorithm (wrong length, NaN)."""

class UrdfError(PoiseError, ValueError):
    """A URDF that cannot become a robot model."""

class Formulation:
    """A state-space formulation of the LIPM (DESIGN §2)."""

    A: Final[Formulation]
    B: Final[Formulation]
    C: Final[Formulation]
    D_PRIME: Final[Formulation]
    D: Final[Formulation]
    E: Final[Formulation]
    @property
    def label(self) -> str:
        """The paper's name: "A", "B", "C", "D'", "D" or "E"."""
    @property
    def state_dim(self) -> int: ...
    @property
    def state_names(self) -> list[str]: ...
    @staticmethod
    def parse(name: str) -> Formulation: ...

class Output:
    """A model output."""

    COP: Final[Output]
    CP: Final[Output]
    COM_VELOCITY: Final[Output]
    @property
    def label(self) -> Literal["cop", "cp", "com_velocity"]: ...

FormulationLike = Union[Formulation, Literal["A", "B", "C", "D'", "D", "E"], str]
OutputLike = Union[Output, Literal["cop", "cp", "com_velocity"], str]
FloatArray = npt.NDArray[np.float64]
ArrayLike = npt.ArrayLike
"""Any array-like of numbers: an array of any dtype or layout, a list, a tuple;
converted to a C-contiguous float64 array (a wrong shape raises ``ModelError``)."""

class Params:
    """Model, horizon and cost parameters; defaults are the DESIGN values."""

    def __init__(
        self,
        *,
        zc: float = 1.05,
        g: float = 9.81,
        dt: float = 0.01,
        n: int = 250,
        q: float = 1.0,
        r: float = 1e-6,
    ) -> None: ...
    @property
    def zc(self) -> float: ...
    @property
    def g(self) -> float: ...
    @property
    def dt(self) -> float: ...
    @property
    def n(self) -> int: ...
    @property
    def q(self) -> float: ...
    @property
    def r(self) -> float: ...
    @property
    def omega(self) -> float:
        """sqrt(g / zc), rad/s."""
    def replace(
        self,
        *,
        zc: float | None = None,
        g: float | None = None,
        dt: float | None = None,
        n: int | None = None,
        q: float | None = None,
        r: float | None = None,
    ) -> Params: ...

def continuous(formulation: FormulationLike, params: Params | None = None) -> tuple[FloatArray, FloatArray]:
    """Continuous (A, B): A (nx, nx), B (nx, 1)."""

def discretize(formulation: FormulationLike, params: Params | None = None) -> tuple[FloatArray, FloatArray]:
    """Discrete (Ad, Bd) at params.dt: exact ZOH, forward Euler for B."""

def output_matrix(formulation: FormulationLike, output: OutputLike, params: Params | None = None) -> FloatArray:
    """Output row C, shape (1, nx). Raises ModelError for the COP of A or B."""

def prediction_matrices(
    formulation: FormulationLike, output: OutputLike, n: int, params: Params | None = None
) -> tuple[FloatArray, FloatArray]:
    """(At, Bt) over n steps: At (n, nx), Bt (n, n) lower-triangular Toeplitz."""

def qp_matrices(
    formulation: FormulationLike,
    output: OutputLike,
    n: int,
    x: ArrayLike,
    zref: ArrayLike,
    params: Params | None = None,
) -> tuple[FloatArray, FloatArray]:
    """Condensed QP (H, f): H = Bt^T Bt + (r/q) I, f = Bt^T (At x - zref)."""

def analyze(horizons: Sequence[float] = ..., params: Params | None = None) -> list[Analysis]:
    """The numerical study (Table II): CN and EV of every formulation and output."""

ConstraintsLike = Literal["hard", "rate_only", "soft"]
BackendLike = Literal["riccati", "clarabel-sparse", "clarabel-condensed", "dual-active-set"]

class Mpc:
    """The real-time MPC of one axis: built once, stepped per tick without allocating."""

    def __init__(
        self,
        formulation: FormulationLike = "D",
        objective: OutputLike = "cop",
        params: Params | None = None,
        *,
        pd_max: float = 2.0,
        constraints: ConstraintsLike = "hard",
        soft_weight: float = 1e4,
        backend: BackendLike = "riccati",
        fast_path: bool = True,
    ) -> None: ...
    @property
    def horizon(self) -> int: ...
    def step(
        self,
        x: float,
        xd: float,
        xdd: float,
        p: float,
        reference: ArrayLike,
        pmin: ArrayLike,
        pmax: ArrayLike,
    ) -> MpcCommand:
        """One tick; arrays have length N (steps 1..N). Raises ValueError on bad input."""
    def condensed_qp(self) -> CondensedQp:
        """The last tick's QP: min 1/2 U'HU + f'U s.t. G U <= b (keys H, f, G, b, slack_weights, slack_of_side)."""
    def stage_qp(self) -> StageQp:
        """The last tick's stage-wise QP (all OcpQp fields)."""

def walk_timeline(seconds: float = 10.0, padding: int = 260, params: Params | None = None) -> WalkTimeline:
    """walk-10s references: t, pref, pmin, pmax, cp_ref."""

def plan(
    duration: float = 100.0,
    formulation: FormulationLike = "D",
    objective: OutputLike = "cp",
    backend: BackendLike = "riccati",
    params: Params | None = None,
    pd_max: float = 2.0,
) -> Plan:
    """One long-horizon QP over the walk-10s pattern continued (DESIGN §6)."""

SchemeLike = Literal["C", "D", "D'", "E", "Eclip", "A", "B"]

def run(
    scenario: Literal["walk-10s", "walk-10s-2d"] = "walk-10s",
    formulation: SchemeLike = "D",
    objective: OutputLike = "cop",
    push: str = "none",
    push_y: str = "none",
    push_profile: npt.ArrayLike | None = None,
    push_profile_dt: float = 0.001,
    push_profile_start: float = 0.0,
    constraints: Literal["hard", "soft"] = "hard",
    qp: Literal["condensed", "sparse"] = "sparse",
    backend: BackendLike | None = None,
    duration: float | None = None,
    params: Params | None = None,
    pd_max: float = 2.0,
    log: str | os.PathLike[str] | None = None,
) -> RunResult:
    """One closed-loop walk (DESIGN §5): MPC at 100 Hz, exact LIPM plant at 1 kHz.

    ``push`` is ``"none"``, ``"const:A"``, ``"const:A:START:END"`` or
    ``"imp:START:DURATION:A"`` (m/s², s); ``push_profile`` gives a sampled push
    instead. ``axes`` maps "x" (and "y") to per-tick traces: x, xd, xdd, p, cp,
    pref, cp_ref, pmin, pmax, a_ext, cop_rate_cmd, cop_rate_applied, next_cop,
    solve_time_us, iterations, status, source.
    """

class BenchCell(TypedDict):
    formulation: str
    footsteps: Literal["fixed", "adaptive", "pinned"]
    objective: Literal["cop", "cp"]
    disturbance: Literal["const", "imp2.40", "imp2.60", "imp2.80"]
    max_accel: float | None
    ratio: float | None
    fail_reason: str | None
    fail_kind: str | None
    fail_accel: float | None
    fail_time: float | None
    saturated_ticks: int | None
    unsolved_ticks: int | None
    runs: int

class BenchReport(TypedDict):
    params: dict[str, object]
    cells: list[BenchCell]
    elapsed_s: float


def walk(
    scenario: Literal["g1-stand", "g1-walk", "g1-walk-pitch5", "g1-walk-roll10"] = "g1-walk",
    formulation: SchemeLike = "D",
    objective: OutputLike = "cop",
    push: str | None = None,
    *,
    backend: BackendLike = "riccati",
    horizon: int = 250,
    mpc_iterations: int | None = 3,
    state: Literal["truth", "estimated"] = "truth",
    sensors: Literal["ideal", "realistic", "harsh"] = "realistic",
    sensor_seed: int = 1,
    stepping: bool = False,
    step_weight: float | None = None,
    step_change_weight: float | None = None,
    aim_threshold: float | None = None,
    log: str | os.PathLike[str] | None = None,
    log_every: int = 20,
    log_format: Literal["foxglove", "ros2"] = "foxglove",
) -> WalkResult:
    """G1 on the multibody plant under the walking controller: MPC (100 Hz) + WBC
    (1 kHz) (DESIGN §11), ``poise walk``'s loop.

    ``push`` is ``"FORCE[N]:START:DURATION:DIRECTION"`` (``x``, ``y``, ``-x``,
    ``-y`` or ``"45deg"``), e.g. ``"60N:2.6:0.1:x"``. Traces are at 100 Hz; the
    per-axis ones are (n, 2) arrays of x and y, ``com`` is (n, 3). ``log`` writes a
    Foxglove MCAP of the robot (every ``log_every``-th plant step) and adds
    ``"log": {"path", "records", "dropped", "bytes"}`` to the result.
    ``stepping=True`` adapts footsteps (see ``WalkingController``); the result's
    ``footstep_offsets`` (n, 4) are then x₁, x₂, y₁, y₂ of the next two footsteps
    from their nominal places at each MPC tick ((0, 4) without).
    """

def bench_disturbance(
    qp: Literal["condensed", "sparse"] = "condensed",
    constraints: Literal["hard", "soft"] = "hard",
    formulations: Sequence[SchemeLike] = ("C", "D", "E", "Eclip"),
    objectives: Sequence[OutputLike] = ("cop", "cp"),
    backend: BackendLike | None = None,
    stepping: bool = False,
    step_weight: float = 1.0,
) -> BenchReport:
    """Maximal rejectable push per controller (paper Table III), as ``poise bench-disturbance --json``.

    ``stepping=True`` adds, as ``--stepping`` does, rows with adaptive footsteps
    (``footsteps == "adaptive"``, footstep cost ``step_weight``) and the same controller
    with its footsteps pinned (``"pinned"``) for C, D and E. Raises ``ValueError`` for an
    unknown name or a ``step_weight`` outside [1e-6, 1e6].
    """
# --- MCAP logs (DESIGN §8) ---------------------------------------------------

def read_log(
    path: str | os.PathLike[str], strict: bool = False
) -> dict[str, dict[str, npt.NDArray[Any] | list[Any]]]:
    """Reads a poise MCAP log into columns: topic -> field -> array, one row per message.

    Every channel poise writes decodes: the controller's (``/state``, ``/reference``,
    ``/command``, ``/solver``, ``/disturbance``, ``/estimate``) and the robot's
    (``/tf``, ``/joint_states``, ``/contacts``, ``/contact_forces``,
    ``/robot_description``). Fields flatten to dotted names (``x.xd``,
    ``header.stamp.sec``) beside ``log_time_ns`` (uint64). Numbers (booleans as 0/1)
    are float64, ``null`` reading as NaN; strings stay strings (numpy unicode arrays).
    A JSON array adds an axis: ``x.predicted_cop`` is (messages, N), ``name`` of
    ``/joint_states`` is (messages, joints) of str. An array of objects gives one
    column per field: ``transforms.child_frame_id`` (messages, frames) holds the names
    of ``transforms.translation.x`` (messages, frames); ``/contacts``'
    ``entities.arrows.pose.position.x`` is (messages, entities, arrows). Arrays that
    change length are padded (NaN, ""). A field whose kind changes between messages is
    a list of the decoded JSON values. ROS 2 bags (CDR messages with ``ros2msg``
    schemas, e.g. ``poise walk --log-format ros2``, or any rosbag2 MCAP) decode by
    their schemas into the same columns (``/tf``'s
    ``transforms.transform.translation.x``).

    The file is streamed from its start, so a log whose writer was killed reads up to
    its last complete chunk; ``strict=True`` raises ``PoiseError`` for such a file
    instead. Messages it cannot decode (a channel of another encoding than JSON, a JSON
    message that does not parse) are skipped with a ``UserWarning`` naming each topic,
    the count and the first reason; ``strict=True`` raises ``PoiseError`` for them.
    Raises ``OSError`` (e.g. ``FileNotFoundError``) when it cannot be read and
    ``PoiseError`` when it is not a regular file (a FIFO, a directory) or not MCAP.
    """

def log_truncated(path: str | os.PathLike[str]) -> str | None:
    """Why reading the log stopped before its end (unfinalised file), or None if complete."""

class SyntheticLogSummary(TypedDict):
    path: str
    recorded: int
    written: int
    messages: int
    bytes: int

def write_synthetic_log(
    path: str | os.PathLike[str],
    samples: int,
    horizon: int,
    axes: int = 2,
    pace_s: float = 0.0,
    chunk_size: int = 1048576,
    flush_interval_s: float = 1.0,
    compression: Literal["zstd", "none"] = "zstd",
) -> SyntheticLogSummary:
    """Writes ``samples`` ticks of closed-form values through poise's real MCAP logger.

    For tests of log readers: tick k has ``t = 0.01 k``, ``x.x = k / 1000``,
    ``y.x = -k / 1000``, ``x.predicted_cop[i] = t + i / 1000`` (``y``: ``t - i / 1000``),
    ``iterations = k`` and status ``"Solved"``. ``pace_s`` sleeps between ticks, so a
    test can kill the process mid-run; the GIL is released throughout. Raises
    ``ValueError`` for bad arguments and ``OSError`` when the file cannot be written.
    """

ReferenceFrameName = Literal["local_world_aligned", "local", "world"]
FrameLike = Union[str, int]

class Robot:
    """A robot model (from URDF) with its rigid-body dynamics, in Pinocchio's conventions.

    ``q = [base position (3), base quaternion xyzw (4), joints]`` and
    ``v = [base linear, base angular]`` in the base frame, then joint rates, for a
    floating base. Spatial vectors are ``[linear; angular]``; gravity (0, 0, -9.81).
    Each Robot owns its model and one workspace, so calls allocate only their
    numpy result. Array arguments are 1-D float64 arrays; a wrong length or a NaN
    raises ``ModelError`` (a ``ValueError``), an unknown frame ``ValueError``.
    """

    @staticmethod
    def from_urdf(path: str | os.PathLike[str], floating_base: bool = True) -> Robot:
        """Loads a URDF file (raises ``UrdfError``)."""
    @staticmethod
    def from_urdf_string(text: str, floating_base: bool = True) -> Robot:
        """Builds a robot from URDF text (raises ``UrdfError``)."""
    @staticmethod
    def builtin(
        name: Literal["g1", "g1_29dof_rev_1_0", "simple_humanoid", "solo12"], floating_base: bool = True
    ) -> Robot:
        """A URDF embedded in the wheel (Unitree G1 29 DoF, simple_humanoid, Solo-12)."""
    @property
    def name(self) -> str: ...
    @property
    def nq(self) -> int: ...
    @property
    def nv(self) -> int: ...
    @property
    def floating_base(self) -> bool: ...
    @property
    def joint_names(self) -> list[str]:
        """Moving joints in Pinocchio's order, without "universe"."""
    @property
    def frame_names(self) -> list[str]:
        """Every frame, "universe" first; the index is the frame id."""
    @property
    def lower_position_limit(self) -> FloatArray: ...
    @property
    def upper_position_limit(self) -> FloatArray: ...
    @property
    def velocity_limit(self) -> FloatArray: ...
    @property
    def effort_limit(self) -> FloatArray: ...
    @property
    def total_mass(self) -> float: ...
    def frame_id(self, name: str) -> int: ...
    def neutral(self) -> FloatArray:
        """The neutral configuration (nq)."""
    def random_configuration(self, seed: int = 0) -> FloatArray:
        """A reproducible random configuration inside the position limits (nq)."""
    def integrate(self, q: ArrayLike, v: ArrayLike, dt: float) -> FloatArray:
        """``q ⊕ v dt`` on the configuration manifold (nq)."""
    def mass_matrix(self, q: ArrayLike) -> FloatArray:
        """M(q) by CRBA, full symmetric (nv × nv)."""
    def rnea(self, q: ArrayLike, v: ArrayLike, a: ArrayLike) -> FloatArray:
        """Inverse dynamics tau = M a + h (nv)."""
    def nonlinear_effects(self, q: ArrayLike, v: ArrayLike) -> FloatArray:
        """h(q, v) = C(q, v) v + g(q) (nv)."""
    def gravity(self, q: ArrayLike) -> FloatArray:
        """g(q) (nv)."""
    def aba(self, q: ArrayLike, v: ArrayLike, tau: ArrayLike) -> FloatArray:
        """Forward dynamics ddq = M⁻¹ (tau - h) by ABA (nv)."""
    def frame_placement(self, q: ArrayLike, frame: FrameLike) -> FloatArray:
        """World placement of a frame, 4 × 4 homogeneous."""
    def frame_jacobian(
        self, q: ArrayLike, frame: FrameLike, reference: ReferenceFrameName = "local_world_aligned"
    ) -> FloatArray:
        """Frame Jacobian, 6 × nv, rows [linear; angular]."""
    def frame_acceleration_drift(
        self, q: ArrayLike, v: ArrayLike, frame: FrameLike, reference: ReferenceFrameName = "local_world_aligned"
    ) -> FloatArray:
        """The drift ``J̇ v`` (6): ``getFrameJacobianTimeVariation(rf) @ v`` in Pinocchio."""
    def com(self, q: ArrayLike) -> FloatArray:
        """Centre of mass, world (3)."""
    def com_jacobian(self, q: ArrayLike) -> FloatArray:
        """COM Jacobian (3 × nv)."""
    def centroidal_map(self, q: ArrayLike) -> FloatArray:
        """Centroidal momentum matrix Ag (6 × nv)."""

class WholeBodyController:
    """The whole-body inverse-dynamics QP (DESIGN §7, paper eqs 22–25) on a robot.

    Maps a COM acceleration command, with COM, swing-foot, COP and posture tasks,
    to joint torques, accelerations and corner contact forces under the
    floating-base equations of motion, rigid stance contacts, torque limits and
    exact friction cones (one second-order cone per sole corner). ``feet`` defaults
    to the G1 soles; otherwise ``[(left_frame, corners), (right_frame, corners)]``
    with 4 × 3 corners in the frame. ``weights`` keys: com, swing, cop, posture,
    base_orientation, qdd_reg, tau_reg, force_reg. ``contact_damping`` (1/s,
    default 20) makes the stance rows J q̈ + J̇v = −k J v (0: rigid contact).
    ``solver``: "ipm" (ours, allocation-free, default)
    or "clarabel" (the reference). Raises ``ConfigError`` (a ``ValueError``) for a
    bad setting, an unknown frame or weight, or a fixed-base robot.
    """

    def __init__(
        self,
        robot: Robot,
        *,
        feet: Sequence[tuple[str, Sequence[Sequence[float]]]] | None = None,
        friction: float | None = None,
        min_normal_force: float | None = None,
        torque_limit_scale: float | None = None,
        weights: dict[str, float] | None = None,
        com_gains: tuple[float, float] | None = None,
        swing_gains: tuple[float, float] | None = None,
        posture_gains: tuple[float, float] | None = None,
        contact_damping: float | None = None,
        max_iter: int | None = None,
        tolerance: float | None = None,
        solver: Literal["ipm", "clarabel"] = "ipm",
    ) -> None: ...
    @property
    def nq(self) -> int: ...
    @property
    def nv(self) -> int: ...
    @property
    def na(self) -> int:
        """Actuated dofs (length of ``tau``), nv - 6."""
    @property
    def solver(self) -> Literal["ipm", "clarabel"]: ...
    @property
    def friction(self) -> float: ...
    @property
    def contact_damping(self) -> float:
        """Velocity damping k of the stance rows J q̈ + J̇v = −k J v, 1/s."""
        ...
    @property
    def torque_limits(self) -> FloatArray:
        """Limits of the actuated dofs (URDF effort × torque_limit_scale)."""
    @property
    def foot_frames(self) -> tuple[str, str]: ...
    def solve(
        self,
        q: ArrayLike,
        v: ArrayLike,
        com_acc: ArrayLike | None = None,
        *,
        contacts: Literal["both", "left", "right"] = "both",
        com_pos: ArrayLike | None = None,
        com_vel: ArrayLike | None = None,
        posture: ArrayLike | None = None,
        cop: tuple[Sequence[float] | None, Sequence[float] | None] | None = None,
        left_foot: ArrayLike | None = None,
        right_foot: ArrayLike | None = None,
    ) -> WbcSolution:
        """One tick at (q, v). Defaults: zero COM acceleration, COM references at the
        current COM position and velocity, posture q* = q, swing feet held at their
        current placements (4 × 4 world targets otherwise). Raises ``ModelError`` (a
        ``ValueError``) for a wrong length or a NaN, ``ValueError`` for an unknown
        contact set, ``RuntimeError`` if the mass matrix is not positive definite.
        The GIL is released during the tick."""


class MultibodyPlant:
    """The multibody plant (DESIGN §10): a vendored robot on compliant, sticking
    contact over a terrain of planes, stepped by semi-implicit Euler (0.5 ms).

    It starts in the robot's standing posture with its lowest contact point ``drop``
    m above the terrain. ``terrain`` is a preset (``"flat"``, ``"pitch5"``: 5° ramp
    rising along +x, ``"roll10"``: 10° side slope) or planes ``(height, pitch, roll,
    origin_x, origin_y)``; the surface is their upper envelope. ``mu`` replaces the
    default friction coefficient 0.8. Bad settings raise ``ConfigError``; a NaN or
    wrong-length torque raises ``ModelError`` and leaves the plant unchanged.
    """

    def __init__(
        self,
        robot: Literal["g1", "solo12", "simple_humanoid"],
        terrain: Literal["flat", "pitch5", "roll10"] | list[tuple[float, float, float, float, float]] = "flat",
        dt: float = 5e-4,
        mu: float | None = None,
        drop: float = 0.02,
    ) -> None: ...
    def step(self, tau: ArrayLike) -> None:
        """One step with one torque per actuated joint (``nu``), saturated at the URDF limits."""
    def step_posture(self, n: int = 1) -> None:
        """``n`` steps holding the robot's standing posture with its joint PD."""
    def posture_torque(self) -> npt.NDArray[np.float64]:
        """The PD posture torques for the current state."""
    def reset(self, q: ArrayLike, v: ArrayLike | None = None) -> None:
        """Restart at (q, v) at t = 0 (Pinocchio layout, base quaternion xyzw)."""
    def add_push(
        self,
        link: str,
        force: tuple[float, float, float],
        torque: tuple[float, float, float] = (0.0, 0.0, 0.0),
        start: float = 0.0,
        duration: float = 0.1,
    ) -> None:
        """A force and torque (world) on a link's origin over [start, start + duration)."""
    def state(self) -> PlantState:
        """``t``, ``q``, ``v``, ``com``, ``com_velocity``, ``com_acceleration``, ``cop``
        (or None), ``foot_cops`` (None for an unloaded foot), ``non_foot_contact``."""
    def contacts(self) -> Contacts:
        """Per contact point: ``position``, ``force`` (n × 3, world), ``normal_force``,
        ``depth``, ``in_contact``, ``sliding``, ``foot`` (-1: not a foot)."""
    def start_log(
        self,
        path: str | os.PathLike[str],
        every: int = 10,
        capacity: int = 4096,
        format: Literal["foxglove", "ros2"] = "foxglove",
    ) -> None:
        """Start the Foxglove robot log (the MCAP writer of ``poise sim --log``): every
        ``every``-th following step is recorded; recording never blocks (drops are
        counted). An open log is finished first. ``format="ros2"`` writes a ROS 2 bag
        (CDR messages with ``ros2msg`` schemas) instead of Foxglove's JSON channels."""
    def stop_log(self) -> LogSummary | None:
        """Finish the log: ``{"path", "records", "dropped", "messages", "bytes"}``, or
        None when no log is open."""
    @property
    def robot(self) -> str: ...
    @property
    def nq(self) -> int: ...
    @property
    def nv(self) -> int: ...
    @property
    def nu(self) -> int: ...
    @property
    def dt(self) -> float: ...
    @property
    def time(self) -> float: ...
    @property
    def mass(self) -> float: ...
    @property
    def contact_params(self) -> ContactParams: ...


class RobotDescription:
    """A biped for the walking controller: its floating-base URDF model, its two feet
    (the frame of each sole and the sole's four corners in that frame, left foot
    first), a standing posture and joint torque limits.

    ``urdf`` is the URDF's text or a path to it; ``feet`` is
    ``[(left_frame, corners (4, 3)), (right_frame, corners (4, 3))]``; ``standing`` a
    full q (nq, Pinocchio layout) or ``standing_joints`` joint angles over the neutral
    posture; ``torque_limits`` (nv - 6) replaces the URDF's effort limits. Bad input
    raises ``ConfigError`` (``UrdfError`` for a URDF that does not parse).
    """

    def __init__(
        self,
        urdf: str | os.PathLike[str],
        feet: Sequence[tuple[str, ArrayLike]],
        standing: ArrayLike | None = None,
        standing_joints: dict[str, float] | None = None,
        torque_limits: ArrayLike | None = None,
        name: str | None = None,
    ) -> None: ...
    @staticmethod
    def builtin(name: Literal["g1", "simple_humanoid"]) -> RobotDescription: ...
    @property
    def name(self) -> str: ...
    @property
    def nq(self) -> int: ...
    @property
    def nv(self) -> int: ...
    @property
    def joint_names(self) -> list[str]:
        """The actuated joints' names in q/v order."""
    @property
    def foot_frames(self) -> tuple[str, str]: ...
    def standing_posture(self) -> npt.NDArray[np.float64]:
        """The standing posture (nq)."""
    def sole_corners(self) -> npt.NDArray[np.float64]:
        """Each sole's corners in its foot frame, (2, 4, 3)."""
    def torque_limits(self) -> npt.NDArray[np.float64]:
        """Joint torque limits (nv - 6), N m."""


class WalkingController:
    """The walking controller (DESIGN §12): observation in, joint command out, once
    per control tick (1 kHz by default); ``stand``, ``walk`` and ``set_footsteps``
    between ticks. The robot stands where its feet are at the first ``step``.

    ``step(t, q, v, foot_wrenches=None)`` takes q (nq) and v (nv) in Pinocchio's
    layout (base quaternion x, y, z, w; base velocities in the base frame; convert
    MuJoCo's with ``poise.from_mujoco``) and optionally the (2, 6) foot wrenches (the
    ground's wrench on each foot about its frame origin, in that frame,
    ``[fx, fy, fz, tx, ty, tz]``), and returns the joint command: apply
    ``tau + kp (q_des - q) + kd (v_des - v)`` (nv - 6 each, actuated joint order).
    The GIL is released while it runs. A bad observation raises ``ModelError`` and
    the controller takes the next one; a command while walking raises
    ``RuntimeError``; a bad setting or command ``ConfigError``.
    """

    def __init__(
        self,
        robot: Literal["g1", "simple_humanoid"] | RobotDescription = "g1",
        *,
        formulation: str = "D",
        objective: Literal["cop", "cp", "com_velocity"] = "cop",
        backend: str = "riccati",
        horizon: int = 250,
        mpc_iterations: int | None = 3,
        control_period: float = 1e-3,
        single_support: float = 0.6,
        double_support: float = 0.2,
        initial_double_support: float = 1.0,
        weight_shift: float = 0.4,
        swing_apex: float = 0.05,
        max_steps: int = 64,
        joint_gains: tuple[float, float] = (0.0, 0.0),
        stepping: bool = False,
        step_weight: float | None = None,
        step_change_weight: float | None = None,
        aim_threshold: float | None = None,
    ) -> None:
        """``stepping=True`` adapts footsteps (DESIGN §14): the MPC chooses the next
        two footsteps within G1-sized reach boxes, the swing foot follows offsets of
        at least ``aim_threshold`` m (default 0.02) until 0.1 s before its horizontal
        motion ends, and an early touch-down re-times the walk. ``step_weight`` is W
        of ½ W δ² per footstep (default 1000), ``step_change_weight`` W_c of
        ½ W_c (δ − δ_last)², the cost of moving a footstep from where the last MPC
        tick put it (default 1000)."""
    def step(
        self,
        t: float,
        q: ArrayLike,
        v: ArrayLike,
        foot_wrenches: ArrayLike | None = None,
    ) -> JointCommand: ...
    def step_sensors(
        self,
        t: float,
        joint_positions: ArrayLike,
        joint_velocities: ArrayLike,
        imu_quat: tuple[float, float, float, float] | npt.NDArray[np.float64],
        imu_gyro: tuple[float, float, float] | npt.NDArray[np.float64],
        imu_acc: tuple[float, float, float] | npt.NDArray[np.float64],
        foot_wrenches: ArrayLike | None = None,
    ) -> JointCommand:
        """One tick from the sensors (state estimator in front of ``step``); imu_quat is x, y, z, w."""
    def estimated_state(self) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """q and v (Pinocchio's layout) the estimator gave at the last ``step_sensors``."""
    def stand(self) -> None:
        """Stand on both feet where they are (refused while walking)."""
    def walk(self, steps: int, step_length: float = 0.2, step_width: float | None = None) -> None:
        """``steps`` steps along +x, left foot first, then close the feet and stand."""
    def set_footsteps(self, steps: ArrayLike, first_swing: Literal["left", "right"] = "left") -> None:
        """Walk through the (n, 2) touch-down places of the swinging feet, alternating."""
    def standing_posture(self) -> npt.NDArray[np.float64]: ...
    def sole_corners(self) -> npt.NDArray[np.float64]:
        """(2, 4, 3): each sole's corners in its foot frame."""
    @property
    def joint_names(self) -> list[str]: ...
    @property
    def foot_frames(self) -> tuple[str, str]: ...
    @property
    def nq(self) -> int: ...
    @property
    def nv(self) -> int: ...
    @property
    def stance(self) -> tuple[bool, bool]: ...
    @property
    def is_standing(self) -> bool: ...
    @property
    def cop_command(self) -> npt.NDArray[np.float64]: ...
    @property
    def measured_cop(self) -> npt.NDArray[np.float64] | None: ...
    @property
    def com(self) -> npt.NDArray[np.float64]: ...
    @property
    def predicted_com(self) -> npt.NDArray[np.float64]:
        """(2, N): the MPC's predicted COM, x and y."""
    @property
    def support_polygon(self) -> npt.NDArray[np.float64]:
        """[[xmin, xmax], [ymin, ymax]]: the MPC's support box now."""
    @property
    def time(self) -> float: ...


def from_mujoco(
    qpos: ArrayLike, qvel: ArrayLike
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """MuJoCo (qpos, qvel) -> Pinocchio (q, v): quaternion wxyz -> xyzw, base linear
    velocity world -> base frame; joints unchanged."""


def to_mujoco(
    q: ArrayLike, v: ArrayLike
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """Pinocchio (q, v) -> MuJoCo (qpos, qvel); the inverse of ``from_mujoco``."""

# --- sweeps (DESIGN §15); the public entry point is poise.sweep (poise/sweeps.py) ---

class SweepSummary(TypedDict):
    total: int
    ran: int
    resumed: int
    errors: int
    interrupted: bool
    elapsed_s: float

def sweep_spec(spec: str) -> dict[str, Any]:
    """Checks a sweep (TOML or JSON text): name, kind, base, axes, metrics, search
    and the number of points. Raises ValueError naming the bad field."""

def sweep_point(spec: str, index: int) -> str:
    """Runs point ``index`` of a sweep; its row as JSON (what a Ray task calls)."""

def sweep_local(spec: str, out: str | os.PathLike[str], jobs: int = 0, fresh: bool = False, progress: bool = True) -> SweepSummary:
    """The local engine: the sweep on ``jobs`` threads (0: one per core) into the
    Parquet table ``out``, resuming unless ``fresh``; Ctrl-C writes what is done
    and raises KeyboardInterrupt."""

class SweepJournal:
    """The journal (``<out>.journal``) and table of a sweep, for engines written in
    Python: pending points, recording finished ones, writing the table."""

    def __init__(self, spec: str, out: str | os.PathLike[str], fresh: bool = False) -> None: ...
    def pending(self) -> list[int]: ...
    @property
    def total(self) -> int: ...
    @property
    def done(self) -> tuple[int, int]:
        """(points done, of which found done when opened)."""
    def record(self, row: str) -> None: ...
    def write_table(self) -> None: ...
