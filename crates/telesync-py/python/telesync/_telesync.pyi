"""Type stubs of telesync's native module (re-exported by `telesync`)."""

from os import PathLike
from typing import Any, Literal, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

Vector = Union[npt.NDArray[np.float64], Sequence[float]]
Array = npt.NDArray[np.float64]
ScenarioSource = Union["Scenario", str, "PathLike[str]"]

__version__: str

class StepError(ValueError):
    """A control step that produced no torque; the controller's state is unchanged."""

class Robot:
    """A serial chain from a base link to a tool link (SI units; q, v, tau have `dof` entries)."""

    @staticmethod
    def from_urdf(
        path: Union[str, "PathLike[str]"],
        tool: str,
        base: Optional[str] = None,
        gravity: Tuple[float, float, float] = (0.0, 0.0, -9.81),
    ) -> "Robot":
        """Loads the chain base → tool from a URDF file under `gravity` (m/s², base frame).
        Raises ValueError naming the file and line of a malformed file."""
    @staticmethod
    def builtin(name: Literal["slave_planar3", "arm7"]) -> "Robot":
        """The paper's slave (gravity (0, −9.81, 0)) or a Franka Panda (gravity (0, 0, −9.81))."""
    @property
    def dof(self) -> int:
        """Number of joints n."""
    @property
    def name(self) -> str: ...
    @property
    def joint_names(self) -> list[str]: ...
    @property
    def lower(self) -> Array:
        """Lower joint limits (n, rad or m)."""
    @property
    def upper(self) -> Array:
        """Upper joint limits (n, rad or m)."""
    @property
    def effort(self) -> Array:
        """Effort limits (n, N·m or N)."""
    @property
    def damping(self) -> Array:
        """Viscous joint friction B (n, N·m·s/rad)."""
    @property
    def armature(self) -> Array:
        """Reflected rotor inertia (n, kg·m²), included in the mass matrix."""
    @property
    def gravity(self) -> Array:
        """Gravity in the base frame (3, m/s²)."""
    def tool_position(self, q: Vector) -> Array:
        """Tool position in the base frame (3, m)."""
    def jacobian(self, q: Vector) -> Array:
        """Positional Jacobian of the tool (3 × n)."""
    def link_end_positions(self, q: Vector) -> Array:
        """Far end of each link (n × 3, m)."""
    def mass_matrix(self, q: Vector) -> Array:
        """M(q) (n × n, kg·m²), rotor inertia on the diagonal."""
    def bias(self, q: Vector, v: Vector) -> Array:
        """C(q, v) v + B v + G(q) (n, N·m): Coriolis, viscous friction and gravity."""
    def gravity_torque(self, q: Vector) -> Array:
        """G(q) (n, N·m)."""
    def forward_dynamics(self, q: Vector, v: Vector, tau: Vector) -> Array:
        """q̈ = M⁻¹(τ − C v − B v − G) (n, rad/s²)."""
    def kinetic_energy(self, q: Vector, v: Vector) -> float:
        """½ vᵀ M v (J)."""
    def potential_energy(self, q: Vector) -> float:
        """Potential energy in gravity (J)."""

class ControllerParams:
    """The controller's parameters; every field is an attribute. Per-axis fields have m
    entries, per-joint fields n."""

    task_axes: list[int]
    kp: list[float]
    kd: list[float]
    ki: list[float]
    gamma: list[float]
    alpha: list[float]
    rho: list[float]
    mu: list[float]
    joint_limit: list[float]
    joint_center: list[float]
    barrier_margin: float
    period: float
    master_scale: float
    master_offset: list[float]
    master_velocity_filter: float
    obstacle_distance: Literal["link_end", "closest_point"]
    link_radius: float
    sensitivity_limit: float
    optimal_term: bool
    gravity_compensation: bool
    sensitivity_scheme: Literal["implicit_explicit", "implicit_trapezoid"]
    null_space_damping: float

    @staticmethod
    def paper(dof: int = 3, **overrides: Any) -> "ControllerParams":
        """The paper's parameters for a `dof`-joint slave, with keyword overrides (a number for
        a per-axis or per-joint field is repeated). Raises ValueError for bad values."""
    @staticmethod
    def from_scenario(scenario: ScenarioSource, **overrides: Any) -> "ControllerParams":
        """A scenario's [controller] section (TOML text, path or Scenario), with overrides."""
    def replace(self, **overrides: Any) -> "ControllerParams":
        """A copy with keyword overrides."""
    @property
    def dof(self) -> int: ...
    def to_dict(self) -> dict[str, Any]: ...

class PaperMaster:
    """The paper's 3-DOF master, eq (17)."""

    def __init__(self, l2: float = 0.25, l3: float = 0.26) -> None: ...
    @property
    def l2(self) -> float: ...
    @property
    def l3(self) -> float: ...
    def tool_position(self, q: Vector) -> Array:
        """End-effector position (3, m)."""
    def inverse_planar(self, x: float, y: float) -> Optional[Array]:
        """Joint angles reaching (x, y) in the plane q1 = 0, or None."""

class StepResult:
    """What one control step returned (task-space fields have m entries)."""

    tau: Array
    """Torque to apply (n, N·m): finite, within the effort limits."""
    tau_o: Array
    target: Array
    target_velocity: Array
    tool: Array
    error: Array
    error_norm: float
    objective: float
    gradient: Array
    clearance: Array
    saturated_joints: int
    limit_violation: bool
    max_abs_sensitivity: float
    sensitivity_clamped: bool
    obstacles_used: int
    obstacles_rejected: int
    oldest_obstacle_age: float
    step_interval: float
    status: Literal["normal", "limit_guard_active", "optimal_term_reset", "optimal_term_held"]
    """What acted besides the paper's law in this step."""
    reset_reason: Optional[
        Literal["sensitivity_clamped", "optimal_term_pinned", "objective_rising", "non_finite"]
    ]
    """Why the divergence monitor reset τ_O in this step; None if it did not."""
    guarded_joints: int
    """Joints the limit guard braked."""
    guard_command_scale: float
    guard_saturated: bool
    tau_o_at_bound: int
    optimal_term_resets: int
    constraints_relaxed: bool
    def to_dict(self) -> dict[str, Any]: ...

class Controller:
    """The paper's controller: τ = Jᵀ F_PID + τ_O, with the on-line optimal term."""

    def __init__(
        self,
        robot: Robot,
        params: Optional[ControllerParams] = None,
        master: Optional[PaperMaster] = None,
    ) -> None: ...
    def step(
        self,
        t: float,
        q: Vector,
        v: Vector,
        *,
        target: Optional[Vector] = None,
        target_velocity: Optional[Vector] = None,
        master_q: Optional[Vector] = None,
        obstacles: Optional[Union[Array, Sequence[Sequence[float]]]] = None,
        obstacle_radius: Optional[Union[float, Vector]] = None,
        obstacle_stamp: Optional[float] = None,
        tau_out: Optional[Array] = None,
    ) -> StepResult:
        """One control tick; with `tau_out` (a writable float64 array of n entries, such as
        MuJoCo's `data.ctrl`) the torque is also written into it. Raises StepError for a rejected
        reading (the state, the master's velocity estimate and `tau_out` unchanged)."""
    def reset(self) -> None: ...
    def set_optimal_term(self, on: bool) -> None: ...
    @property
    def optimal_term(self) -> bool: ...
    @property
    def params(self) -> ControllerParams: ...
    @property
    def dof(self) -> int: ...
    @property
    def task_dim(self) -> int: ...
    @property
    def state(self) -> dict[str, Any]:
        """{"q_i": (m,), "tau_o": (n,), "S": ((2n + m) × n), "ticks": int, "master_time":
        float or None, "master_velocity": (m,) or None}."""

class Plant:
    """telesync's simulated slave (RK4, torque held)."""

    def __init__(self, robot: Robot, q0: Vector) -> None: ...
    @property
    def q(self) -> Array: ...
    @property
    def v(self) -> Array: ...
    def advance(self, tau: Vector, duration: float, substeps: int = 1) -> None: ...

class Scenario:
    """A scenario, checked and built (the default: the paper's experiment)."""

    def __init__(self, source: Optional[Union[str, "PathLike[str]"]] = None) -> None: ...
    @property
    def name(self) -> str: ...
    @property
    def text(self) -> str: ...
    @property
    def duration(self) -> float: ...
    @property
    def transient(self) -> float: ...
    @property
    def period(self) -> float: ...
    @property
    def substeps(self) -> int: ...
    @property
    def camera_rate(self) -> float: ...
    @property
    def initial_q(self) -> Array: ...
    @property
    def obstacle_radii(self) -> Array: ...
    def robot(self) -> Robot: ...
    def controller_params(self) -> ControllerParams: ...
    def master(self) -> PaperMaster: ...
    def master_q(self, t: float) -> Optional[Array]:
        """The master's joint readings at t (3, rad), None where out of reach."""
    def target(self, t: float) -> Optional[Array]:
        """The slave's target on the task axes at t (m)."""
    def obstacles(self, t: float) -> Array:
        """True obstacle centres at t (k × 3, m)."""
    def master_q_path(self, times: Vector) -> Array:
        """The master's readings at each time (T × 3, rad), NaN rows where out of reach."""
    def target_path(self, times: Vector) -> Array:
        """The slave's target at each time (T × m, m), NaN rows where out of reach."""
    def obstacle_path(self, times: Vector) -> Array:
        """True obstacle centres at each time (T × k × 3, m)."""

def default_scenario() -> str:
    """The default scenario's TOML text."""

def run(
    scenario: Optional[ScenarioSource] = None,
    *,
    optimal: bool = True,
    camera: Optional[Literal["vision", "true_position"]] = None,
) -> Tuple[dict[str, Any], dict[str, Array]]:
    """Runs a scenario once: (summary, per-tick log columns)."""
