"""powerhead: kinematics, workspace and limit protection of the 1T2R parallel power head.

The public API in one place::

    import powerhead as ph
    head = ph.Head()                                   # the paper's head
    sol = ph.inverse_kinematics(head, z_platform=0.75, theta=0.5236, psi=0.0)
    fk = ph.forward_kinematics(head, sol.q)            # (N, 3) legs -> poses
    check = ph.check_for("certified", head)            # or "exact", "paper": one Check interface
    check.inside(sol.q), check.evaluate(*sol.q[0]).margins

Units are SI and angles are radians; see docs/conventions.md for the frames.
"""

import ast
import functools
import importlib
from pathlib import Path
from typing import TYPE_CHECKING, Any

# The public API, listed once: the imports below. Type checkers read them; at run time each
# name loads on first use (PEP 562, :func:`__getattr__` reads this list), so that ``import
# powerhead`` and the CLI start fast.
if TYPE_CHECKING:
    from powerhead.app.external.nc_check import check_nc_file as check_nc_file
    from powerhead.calibration.identification import CalibrationResult as CalibrationResult
    from powerhead.calibration.identification import calibrate as calibrate
    from powerhead.calibration.measurements import Measurements as Measurements
    from powerhead.calibration.measurements import read_measurements as read_measurements
    from powerhead.calibration.plan import MeasurementPlan as MeasurementPlan
    from powerhead.calibration.plan import plan_measurements as plan_measurements
    from powerhead.constraints.margins import MARGIN_NAMES as MARGIN_NAMES
    from powerhead.constraints.margins import Margins as Margins
    from powerhead.constraints.margins import constraint_margins as constraint_margins
    from powerhead.constraints.margins import margins_of as margins_of
    from powerhead.exceptions import CertificationError as CertificationError
    from powerhead.exceptions import ConvergenceError as ConvergenceError
    from powerhead.exceptions import HeadDescriptionError as HeadDescriptionError
    from powerhead.exceptions import InputError as InputError
    from powerhead.exceptions import InternalError as InternalError
    from powerhead.exceptions import PowerheadError as PowerheadError
    from powerhead.exceptions import SetupError as SetupError
    from powerhead.exceptions import UnreachableError as UnreachableError
    from powerhead.exceptions import UrdfError as UrdfError
    from powerhead.exceptions import UserInputError as UserInputError
    from powerhead.kinematics.as_built_model import forward_as_built as forward_as_built
    from powerhead.kinematics.as_built_model import inverse_as_built as inverse_as_built
    from powerhead.kinematics.attitude import attitude_from_nutation as attitude_from_nutation
    from powerhead.kinematics.attitude import nutation_from_attitude as nutation_from_attitude
    from powerhead.kinematics.attitude import tool_axis as tool_axis
    from powerhead.kinematics.attitude import z_platform_from_tool as z_platform_from_tool
    from powerhead.kinematics.attitude import z_tool_from_platform as z_tool_from_platform
    from powerhead.kinematics.forward import ForwardSolution as ForwardSolution
    from powerhead.kinematics.forward import forward_kinematics as forward_kinematics
    from powerhead.kinematics.forward import forward_pose as forward_pose
    from powerhead.kinematics.inverse import InverseSolution as InverseSolution
    from powerhead.kinematics.inverse import inverse_kinematics as inverse_kinematics
    from powerhead.kinematics.inverse import leg_lengths as leg_lengths
    from powerhead.kinematics.jacobian import leg_jacobian as leg_jacobian
    from powerhead.kinematics.machine_kinematics import machine_forward as machine_forward
    from powerhead.kinematics.machine_kinematics import machine_inverse as machine_inverse
    from powerhead.limits.checks.as_built_check import AsBuiltExactCheck as AsBuiltExactCheck
    from powerhead.limits.checks.box import PAPER_BOX as PAPER_BOX
    from powerhead.limits.checks.box import OperatingBox as OperatingBox
    from powerhead.limits.checks.certified_check import CertifiedCheck as CertifiedCheck
    from powerhead.limits.checks.check import METHODS as METHODS
    from powerhead.limits.checks.check import Check as Check
    from powerhead.limits.checks.check import CheckResult as CheckResult
    from powerhead.limits.checks.exact_check import ExactCheck as ExactCheck
    from powerhead.limits.checks.paper_check import PaperCheck as PaperCheck
    from powerhead.limits.checks.thresholds import PAPER_THRESHOLDS as PAPER_THRESHOLDS
    from powerhead.limits.checks.thresholds import Thresholds as Thresholds
    from powerhead.limits.checks.thresholds import derive_thresholds as derive_thresholds
    from powerhead.limits.controller.core_files import core_files as core_files
    from powerhead.limits.controller.core_files import core_st as core_st
    from powerhead.limits.controller.linuxcnc import linuxcnc_files as linuxcnc_files
    from powerhead.limits.guard.limit_guard import GuardConfig as GuardConfig
    from powerhead.limits.guard.limit_guard import GuardResult as GuardResult
    from powerhead.limits.guard.limit_guard import LimitGuard as LimitGuard
    from powerhead.limits.paths.nc_program import ProgramResult as ProgramResult
    from powerhead.limits.paths.path_check import PathResult as PathResult
    from powerhead.limits.paths.path_check import check_path as check_path
    from powerhead.limits.paths.replay import Replay as Replay
    from powerhead.limits.paths.replay import replay as replay
    from powerhead.limits.stores.check_store import certified_check_for as certified_check_for
    from powerhead.limits.stores.check_store import check_for as check_for
    from powerhead.robot.as_built import AsBuiltHead as AsBuiltHead
    from powerhead.robot.as_built import JointGeometry as JointGeometry
    from powerhead.robot.bodies import CollisionSizes as CollisionSizes
    from powerhead.robot.head import Head as Head
    from powerhead.robot.head import Limits as Limits
    from powerhead.robot.head import paper_head as paper_head
    from powerhead.robot.head_file import dump_head as dump_head
    from powerhead.robot.head_file import load_as_built as load_as_built
    from powerhead.robot.head_file import load_head as load_head
    from powerhead.robot.head_file import load_machine as load_machine
    from powerhead.robot.head_file import parse_head as parse_head
    from powerhead.robot.head_file import save_head as save_head
    from powerhead.robot.machine import Machine as Machine
    from powerhead.robot.mjcf_writer import mjcf_string as mjcf_string
    from powerhead.robot.mjcf_writer import write_mjcf as write_mjcf
    from powerhead.robot.urdf_reader import head_from_urdf as head_from_urdf
    from powerhead.robot.urdf_writer import urdf_string as urdf_string
    from powerhead.robot.urdf_writer import write_urdf as write_urdf
    from powerhead.workspace.boundary_search import Workspace as Workspace
    from powerhead.workspace.boundary_search import compute_workspace as compute_workspace

__version__ = "0.1.0"


@functools.cache
def _api() -> dict[str, tuple[str, str]]:
    """Each public name → (module, attribute), read from the imports under TYPE_CHECKING
    above: they are the one list of the public API (type checkers read them; this loads
    them)."""
    tree = ast.parse(Path(__file__).read_text(encoding="utf-8"))
    for node in tree.body:
        if isinstance(node, ast.If) and getattr(node.test, "id", "") == "TYPE_CHECKING":
            return {
                alias.asname or alias.name: (str(imp.module), alias.name)
                for imp in node.body
                if isinstance(imp, ast.ImportFrom)
                for alias in imp.names
            }
    raise ImportError("powerhead/__init__.py has lost its TYPE_CHECKING imports")


def __getattr__(name: str) -> Any:
    if name == "__all__":
        return sorted([*_api(), "__version__"])
    if name not in _api():
        raise AttributeError(f"module 'powerhead' has no attribute {name!r}")
    module, attr = _api()[name]
    value = getattr(importlib.import_module(module), attr)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted([*_api(), "__version__"])
