"""Type stubs of the native module ``poise._poise``."""

from typing import Final, Literal, Sequence, TypedDict, Union

import numpy as np
import numpy.typing as npt

__version__: Final[str]
INV_EPS: Final[float]
"""1/eps of float64; a condition number past it leaves no correct digit."""

class PoiseError(Exception):
    """Base class of every error raised by poise."""

class ConfigError(PoiseError, ValueError):
    """Invalid parameters or configuration."""

class ModelError(PoiseError, ValueError):
    """A request the chosen model cannot answer (e.g. the COP of A or B)."""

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
    x: FloatArray,
    zref: FloatArray,
    params: Params | None = None,
) -> tuple[FloatArray, FloatArray]:
    """Condensed QP (H, f): H = Bt^T Bt + (r/q) I, f = Bt^T (At x - zref)."""

class StudyRow(TypedDict):
    formulation: str
    output: Literal["cop", "cp"]
    horizon_s: float
    n: int
    cn: float
    ev: float
    past_inv_eps: bool
    bt_last_row: FloatArray

def analyze(horizons: Sequence[float] = ..., params: Params | None = None) -> list[StudyRow]:
    """The numerical study (Table II): CN and EV of every formulation and output."""

ConstraintsLike = Literal["hard", "rate_only", "soft"]
BackendLike = Literal["riccati", "clarabel-sparse", "clarabel-condensed", "dual-active-set"]

class CommandDict(TypedDict):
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
        reference: FloatArray,
        pmin: FloatArray,
        pmax: FloatArray,
    ) -> CommandDict:
        """One tick; arrays have length N (steps 1..N). Raises ValueError on bad input."""
    def condensed_qp(self) -> dict[str, FloatArray | list[int]]:
        """The last tick's QP: min 1/2 U'HU + f'U s.t. G U <= b (keys H, f, G, b, slack_weights, slack_of_side)."""
    def stage_qp(self) -> dict[str, FloatArray]:
        """The last tick's stage-wise QP (all OcpQp fields)."""

def walk_timeline(seconds: float = 10.0, padding: int = 260, params: Params | None = None) -> dict[str, FloatArray]:
    """walk-10s references: t, pref, pmin, pmax, cp_ref."""

def plan(
    duration: float = 100.0,
    formulation: FormulationLike = "D",
    objective: OutputLike = "cp",
    backend: BackendLike = "riccati",
    params: Params | None = None,
    pd_max: float = 2.0,
) -> dict[str, float | int | str | FloatArray]:
    """One long-horizon QP over the walk-10s pattern continued (DESIGN §6)."""
