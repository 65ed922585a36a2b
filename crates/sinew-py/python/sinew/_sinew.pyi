"""Type stubs of the sinew extension module (sinew._sinew), re-exported by `sinew`."""

import os
from typing import Any, Dict, Mapping, Optional, Sequence, Union

import numpy as np
import numpy.typing as npt

__version__: str

ArrayLike = npt.ArrayLike
F64 = npt.NDArray[np.float64]
PathLike = Union[str, "os.PathLike[str]"]

def builtins() -> list[tuple[str, str]]:
    """The built-in model names (humanoid, panda, ur5, iiwa, g1), each with what it is."""

def load(path_or_builtin: PathLike, *, floating_base: bool = False, scale: Optional[float] = None) -> Model:
    """Load a .bvh, .urdf, .gltf/.glb (a skin's joints), MJCF (.xml, .mjcf) or .sdf file, or a
    built-in model; a path that exists wins over a built-in
    name. `floating_base` adds a free joint `root_joint` above a fixed-base robot; `scale`
    multiplies every length. FileNotFoundError for a missing file, ValueError
    (naming the file and the line) for a malformed one."""

def load_clip(path_or_builtin: PathLike) -> Clip:
    """Load a BVH clip ("humanoid": the built-in GAMES-105 walk)."""

def retarget(
    clip: Clip,
    to: PathLike,
    *,
    scale: Optional[float] = None,
    ground: float = 0.0,
    fps: Optional[float] = None,
    map: Optional[str] = None,
    floating_base: bool = False,
) -> Dict[str, Any]:
    """Retarget a humanoid clip onto a robot or character ("g1", "humanoid", a .urdf or .bvh):
    the arrays of the retarget NPZ (fps, root_pos, root_rot, dof_pos, joint_names, body_names,
    body_pos) and q, the target's configurations."""

class Posture:
    """A pull toward `q_ref` (nq values); priority 1 and up acts in the goals' null space."""
    weight: float
    priority: int
    def __init__(self, q_ref: ArrayLike, weight: float = 0.1, priority: Optional[int] = 1) -> None: ...
    @property
    def q_ref(self) -> F64: ...

class Damping:
    """A pull toward the previous solution `q_prev`, for smooth tracking."""
    weight: float
    priority: int
    def __init__(self, q_prev: ArrayLike, weight: float = 0.1, priority: Optional[int] = 1) -> None: ...

class Attach:
    """A closed loop: frame `a` held at the point (3-vector) or pose (4x4) `offset` of frame `b`."""
    a: str
    b: str
    weight: float
    priority: int
    def __init__(
        self,
        a: str,
        b: str,
        offset: Optional[ArrayLike] = None,
        weight: float = 1.0,
        priority: Optional[int] = 0,
    ) -> None: ...

class VelocityLimit:
    """No coordinate moves more than v_max * dt from the start: `v_max` one speed, nv speeds, or
    "model" (the URDF file's speeds)."""
    dt: float
    def __init__(self, v_max: Union[float, ArrayLike, str], dt: float) -> None: ...

class IkResult:
    """The result of Model.ik."""
    q: F64
    status: str
    position_error: float
    orientation_error: float
    iterations: int
    time_us: float
    method: str
    @property
    def converged(self) -> bool: ...

class BatchResult:
    """The result of Model.ik_batch: one row per target."""
    q: F64
    status: npt.NDArray[np.str_]
    converged: npt.NDArray[np.bool_]
    position_error: F64
    orientation_error: F64
    iterations: npt.NDArray[np.int64]
    time_us: F64
    method: npt.NDArray[np.str_]
    def __len__(self) -> int: ...

class Model:
    """An immutable kinematic model (BVH character or URDF robot)."""
    @property
    def name(self) -> str: ...
    @property
    def nq(self) -> int: ...
    @property
    def nv(self) -> int: ...
    @property
    def joint_names(self) -> list[str]: ...
    @property
    def frame_names(self) -> list[str]: ...
    @property
    def default_base(self) -> str: ...
    @property
    def lower(self) -> F64: ...
    @property
    def upper(self) -> F64: ...
    def neutral(self) -> F64: ...
    def random(self, seed: int) -> F64: ...
    def q_index(self, joint: str) -> int: ...
    def v_index(self, joint: str) -> int: ...
    def within_limits(self, q: ArrayLike, tol: float = 1e-9) -> bool: ...
    def fk(self, q: ArrayLike, frame: Optional[str] = None) -> F64:
        """One frame's world pose (4, 4), or every frame's (len(frame_names), 4, 4)."""
    def jacobian(self, q: ArrayLike, frame: str, base: Optional[str] = None) -> F64:
        """The (6, nv) geometric Jacobian [linear; angular] of `frame`, world coordinates."""
    def ik(
        self,
        goals: Mapping[str, ArrayLike],
        *,
        q0: Optional[ArrayLike] = None,
        base: Optional[str] = None,
        hold: str = "position",
        method: str = "auto",
        tol: float = 1e-4,
        rot_tol: float = 1e-4,
        max_iters: Optional[int] = None,
        time_budget: Optional[float] = None,
        tasks: Optional[Sequence[Union[Posture, Damping, Attach]]] = None,
        limits: Optional[Sequence[VelocityLimit]] = None,
        prior: Optional[Prior] = None,
        prior_weight: float = 1e-6,
    ) -> IkResult:
        """Inverse kinematics: goals {frame: 3-vector position or 4x4 pose}."""
    def ik_batch(
        self,
        frame: str,
        targets: ArrayLike,
        *,
        q0: Optional[ArrayLike] = None,
        base: Optional[str] = None,
        hold: str = "position",
        method: str = "auto",
        tol: float = 1e-4,
        rot_tol: float = 1e-4,
        max_iters: Optional[int] = None,
        time_budget: Optional[float] = None,
        tasks: Optional[Sequence[Union[Posture, Damping, Attach]]] = None,
        limits: Optional[Sequence[VelocityLimit]] = None,
        prior: Optional[Prior] = None,
        prior_weight: float = 1e-6,
        threads: Optional[int] = None,
    ) -> BatchResult:
        """One goal per row of targets (N, 3) or (N, 4, 4), in parallel with the GIL released."""

class Clip:
    """A BVH motion clip: a character model and one configuration per frame."""
    @property
    def model(self) -> Model: ...
    @property
    def fps(self) -> float: ...
    @property
    def frame_time(self) -> float: ...
    @property
    def q(self) -> F64: ...
    def __len__(self) -> int: ...
    def with_q(self, q: ArrayLike) -> Clip: ...
    def positions(self) -> F64:
        """(frames, len(model.frame_names), 3) world positions of every frame."""
    def edit(
        self,
        *,
        lock_feet: bool = False,
        pins: Optional[Mapping[str, ArrayLike]] = None,
        ground: Optional[float] = None,
        blend: float = 0.1,
    ) -> Clip: ...
    def save(self, path: PathLike, *, overwrite: bool = False) -> None: ...

class Prior:
    """A Gaussian or Gaussian-mixture pose prior."""
    @staticmethod
    def fit(
        clips: Sequence[Clip],
        *,
        components: Optional[int] = None,
        mirror: bool = False,
        stride: Optional[int] = None,
        max_iters: Optional[int] = None,
        seed: Optional[int] = None,
    ) -> Prior: ...
    @staticmethod
    def load(path_or_builtin: PathLike) -> Prior: ...
    def save(self, path: PathLike, *, overwrite: bool = False) -> None: ...
    @property
    def name(self) -> str: ...
    def nll(self, model: Model, q: ArrayLike) -> float: ...
