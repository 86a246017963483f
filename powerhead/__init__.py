"""powerhead: kinematics, workspace and limit protection of the 1T2R parallel power head.

The public API in one place::

    import powerhead as ph
    head = ph.Head()                                   # the paper's head
    sol = ph.inverse_kinematics(head, z_platform=0.75, theta=0.5236, psi=0.0)
    fk = ph.forward_kinematics(head, sol.q)            # (N, 3) legs -> poses

Units are SI and angles are radians; see docs/conventions.md for the frames.
"""

from pathlib import Path as _Path

# The subpackages live beside this folder in the source tree (robot/, kinematics/, ...) and are
# mapped into powerhead by setuptools' package-dir on install. When powerhead is imported
# straight from a checkout (the repository root on sys.path), find them there too.
_here = _Path(__file__).resolve().parent
if not (_here / "robot").is_dir() and (_here.parent / "robot" / "head.py").is_file():
    __path__.append(str(_here.parent))

from powerhead.exceptions import (
    ConvergenceError,
    HeadDescriptionError,
    InputError,
    PowerheadError,
    UnreachableError,
    UrdfError,
)
from powerhead.kinematics.attitude import (
    attitude_from_nutation,
    nutation_from_attitude,
    tool_axis,
    z_platform_from_tool,
    z_tool_from_platform,
)
from powerhead.kinematics.forward import ForwardSolution, forward_kinematics, forward_pose
from powerhead.kinematics.inverse import InverseSolution, inverse_kinematics, leg_lengths
from powerhead.kinematics.jacobian import leg_jacobian
from powerhead.robot.head import CollisionSizes, Head, Limits, paper_head
from powerhead.robot.head_file import dumps as dump_head
from powerhead.robot.head_file import load as load_head
from powerhead.robot.head_file import loads as parse_head
from powerhead.robot.head_file import save as save_head

__version__ = "0.1.0"

__all__ = [
    "CollisionSizes",
    "ConvergenceError",
    "ForwardSolution",
    "Head",
    "HeadDescriptionError",
    "InputError",
    "InverseSolution",
    "Limits",
    "PowerheadError",
    "UnreachableError",
    "UrdfError",
    "__version__",
    "attitude_from_nutation",
    "dump_head",
    "forward_kinematics",
    "forward_pose",
    "inverse_kinematics",
    "leg_jacobian",
    "leg_lengths",
    "load_head",
    "nutation_from_attitude",
    "paper_head",
    "parse_head",
    "save_head",
    "tool_axis",
    "z_platform_from_tool",
    "z_tool_from_platform",
]
