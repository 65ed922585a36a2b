"""sinew: inverse kinematics for characters and robot arms, with NumPy arrays in and out.

    >>> import numpy as np, sinew
    >>> panda = sinew.load("panda")
    >>> goal = panda.fk(panda.random(seed=7), "panda_hand_tcp")        # a reachable 4x4 pose
    >>> r = panda.ik({"panda_hand_tcp": goal})
    >>> r.status
    'converged'
    >>> bool(np.allclose(panda.fk(r.q, "panda_hand_tcp"), goal, atol=1e-4))
    True

`load` reads a BVH or URDF file or a built-in model (`builtins()`); `Model.fk`,
`Model.jacobian`, `Model.ik` and `Model.ik_batch` (parallel, the GIL released) work on float64
arrays; `load_clip` reads BVH clips; `retarget` puts a clip onto a robot or another
character; `Prior` fits pose priors. See `help(sinew.Model.ik)`.
"""

from ._sinew import (
    Attach,
    BatchResult,
    Clip,
    Damping,
    IkResult,
    Model,
    Posture,
    Prior,
    VelocityLimit,
    __version__,
    builtins,
    load,
    load_clip,
    retarget,
)

__all__ = [
    "Attach",
    "BatchResult",
    "Clip",
    "Damping",
    "IkResult",
    "Model",
    "Posture",
    "Prior",
    "VelocityLimit",
    "__version__",
    "builtins",
    "load",
    "load_clip",
    "retarget",
]
