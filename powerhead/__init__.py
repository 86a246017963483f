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

import importlib
from typing import TYPE_CHECKING, Any

# The names below load on first use (PEP 562), so that ``import powerhead`` and the CLI start
# fast; type checkers read the imports under TYPE_CHECKING.
if TYPE_CHECKING:
    from powerhead.app.check_store import certified_check_for, check_for
    from powerhead.app.nc_check import check_nc_file
    from powerhead.constraints.margins import MARGIN_NAMES, Margins, constraint_margins, margins_of
    from powerhead.exceptions import (
        CertificationError,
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
    from powerhead.kinematics.machine_kinematics import machine_forward, machine_inverse
    from powerhead.limits.checks.box import PAPER_BOX, OperatingBox
    from powerhead.limits.checks.certified_check import CertifiedCheck
    from powerhead.limits.checks.check import METHODS, Check, CheckResult
    from powerhead.limits.checks.exact_check import ExactCheck
    from powerhead.limits.checks.paper_check import PaperCheck
    from powerhead.limits.checks.thresholds import PAPER_THRESHOLDS, Thresholds, derive_thresholds
    from powerhead.limits.controller.core_files import core_files, core_st
    from powerhead.limits.controller.linuxcnc import linuxcnc_files
    from powerhead.limits.guard.limit_guard import GuardConfig, GuardResult, LimitGuard
    from powerhead.limits.paths.nc_program import ProgramResult
    from powerhead.limits.paths.path_check import PathResult, check_path
    from powerhead.limits.paths.replay import Replay, replay
    from powerhead.robot.bodies import CollisionSizes
    from powerhead.robot.head import Head, Limits, paper_head
    from powerhead.robot.head_file import dumps as dump_head
    from powerhead.robot.head_file import load as load_head
    from powerhead.robot.head_file import load_machine
    from powerhead.robot.head_file import loads as parse_head
    from powerhead.robot.head_file import save as save_head
    from powerhead.robot.machine import Machine
    from powerhead.robot.mjcf_writer import mjcf_string, write_mjcf
    from powerhead.robot.urdf_reader import head_from_urdf
    from powerhead.robot.urdf_writer import urdf_string, write_urdf
    from powerhead.workspace.boundary_search import Workspace, compute_workspace

_LAZY: dict[str, tuple[str, str]] = {
    "Machine": ("powerhead.robot.machine", "Machine"),
    "ProgramResult": ("powerhead.limits.paths.nc_program", "ProgramResult"),
    "check_nc_file": ("powerhead.app.nc_check", "check_nc_file"),
    "core_files": ("powerhead.limits.controller.core_files", "core_files"),
    "core_st": ("powerhead.limits.controller.core_files", "core_st"),
    "linuxcnc_files": ("powerhead.limits.controller.linuxcnc", "linuxcnc_files"),
    "load_machine": ("powerhead.robot.head_file", "load_machine"),
    "machine_forward": ("powerhead.kinematics.machine_kinematics", "machine_forward"),
    "machine_inverse": ("powerhead.kinematics.machine_kinematics", "machine_inverse"),
    "CertificationError": ("powerhead.exceptions", "CertificationError"),
    "CertifiedCheck": ("powerhead.limits.checks.certified_check", "CertifiedCheck"),
    "Check": ("powerhead.limits.checks.check", "Check"),
    "CheckResult": ("powerhead.limits.checks.check", "CheckResult"),
    "CollisionSizes": ("powerhead.robot.bodies", "CollisionSizes"),
    "ConvergenceError": ("powerhead.exceptions", "ConvergenceError"),
    "ExactCheck": ("powerhead.limits.checks.exact_check", "ExactCheck"),
    "ForwardSolution": ("powerhead.kinematics.forward", "ForwardSolution"),
    "GuardConfig": ("powerhead.limits.guard.limit_guard", "GuardConfig"),
    "GuardResult": ("powerhead.limits.guard.limit_guard", "GuardResult"),
    "Head": ("powerhead.robot.head", "Head"),
    "HeadDescriptionError": ("powerhead.exceptions", "HeadDescriptionError"),
    "InputError": ("powerhead.exceptions", "InputError"),
    "InverseSolution": ("powerhead.kinematics.inverse", "InverseSolution"),
    "LimitGuard": ("powerhead.limits.guard.limit_guard", "LimitGuard"),
    "Limits": ("powerhead.robot.head", "Limits"),
    "MARGIN_NAMES": ("powerhead.constraints.margins", "MARGIN_NAMES"),
    "METHODS": ("powerhead.limits.checks.check", "METHODS"),
    "Margins": ("powerhead.constraints.margins", "Margins"),
    "OperatingBox": ("powerhead.limits.checks.box", "OperatingBox"),
    "PAPER_BOX": ("powerhead.limits.checks.box", "PAPER_BOX"),
    "PAPER_THRESHOLDS": ("powerhead.limits.checks.thresholds", "PAPER_THRESHOLDS"),
    "PaperCheck": ("powerhead.limits.checks.paper_check", "PaperCheck"),
    "PathResult": ("powerhead.limits.paths.path_check", "PathResult"),
    "PowerheadError": ("powerhead.exceptions", "PowerheadError"),
    "Replay": ("powerhead.limits.paths.replay", "Replay"),
    "Thresholds": ("powerhead.limits.checks.thresholds", "Thresholds"),
    "UnreachableError": ("powerhead.exceptions", "UnreachableError"),
    "UrdfError": ("powerhead.exceptions", "UrdfError"),
    "Workspace": ("powerhead.workspace.boundary_search", "Workspace"),
    "attitude_from_nutation": ("powerhead.kinematics.attitude", "attitude_from_nutation"),
    "certified_check_for": ("powerhead.app.check_store", "certified_check_for"),
    "check_for": ("powerhead.app.check_store", "check_for"),
    "check_path": ("powerhead.limits.paths.path_check", "check_path"),
    "compute_workspace": ("powerhead.workspace.boundary_search", "compute_workspace"),
    "constraint_margins": ("powerhead.constraints.margins", "constraint_margins"),
    "derive_thresholds": ("powerhead.limits.checks.thresholds", "derive_thresholds"),
    "dump_head": ("powerhead.robot.head_file", "dumps"),
    "forward_kinematics": ("powerhead.kinematics.forward", "forward_kinematics"),
    "forward_pose": ("powerhead.kinematics.forward", "forward_pose"),
    "inverse_kinematics": ("powerhead.kinematics.inverse", "inverse_kinematics"),
    "leg_jacobian": ("powerhead.kinematics.jacobian", "leg_jacobian"),
    "leg_lengths": ("powerhead.kinematics.inverse", "leg_lengths"),
    "load_head": ("powerhead.robot.head_file", "load"),
    "margins_of": ("powerhead.constraints.margins", "margins_of"),
    "nutation_from_attitude": ("powerhead.kinematics.attitude", "nutation_from_attitude"),
    "paper_head": ("powerhead.robot.head", "paper_head"),
    "parse_head": ("powerhead.robot.head_file", "loads"),
    "replay": ("powerhead.limits.paths.replay", "replay"),
    "save_head": ("powerhead.robot.head_file", "save"),
    "head_from_urdf": ("powerhead.robot.urdf_reader", "head_from_urdf"),
    "urdf_string": ("powerhead.robot.urdf_writer", "urdf_string"),
    "mjcf_string": ("powerhead.robot.mjcf_writer", "mjcf_string"),
    "write_mjcf": ("powerhead.robot.mjcf_writer", "write_mjcf"),
    "write_urdf": ("powerhead.robot.urdf_writer", "write_urdf"),
    "tool_axis": ("powerhead.kinematics.attitude", "tool_axis"),
    "z_platform_from_tool": ("powerhead.kinematics.attitude", "z_platform_from_tool"),
    "z_tool_from_platform": ("powerhead.kinematics.attitude", "z_tool_from_platform"),
}


def __getattr__(name: str) -> Any:
    if name not in _LAZY:
        raise AttributeError(f"module 'powerhead' has no attribute {name!r}")
    module, attr = _LAZY[name]
    value = getattr(importlib.import_module(module), attr)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(__all__)


__version__ = "0.1.0"

__all__ = [
    "MARGIN_NAMES",
    "METHODS",
    "PAPER_BOX",
    "PAPER_THRESHOLDS",
    "CertificationError",
    "CertifiedCheck",
    "Check",
    "CheckResult",
    "CollisionSizes",
    "ConvergenceError",
    "ExactCheck",
    "ForwardSolution",
    "GuardConfig",
    "GuardResult",
    "Head",
    "HeadDescriptionError",
    "InputError",
    "InverseSolution",
    "LimitGuard",
    "Limits",
    "Machine",
    "Margins",
    "OperatingBox",
    "PaperCheck",
    "PathResult",
    "PowerheadError",
    "ProgramResult",
    "Replay",
    "Thresholds",
    "UnreachableError",
    "UrdfError",
    "Workspace",
    "__version__",
    "attitude_from_nutation",
    "certified_check_for",
    "check_for",
    "check_nc_file",
    "check_path",
    "compute_workspace",
    "constraint_margins",
    "core_files",
    "core_st",
    "derive_thresholds",
    "dump_head",
    "forward_kinematics",
    "forward_pose",
    "head_from_urdf",
    "inverse_kinematics",
    "leg_jacobian",
    "leg_lengths",
    "linuxcnc_files",
    "load_head",
    "load_machine",
    "machine_forward",
    "machine_inverse",
    "margins_of",
    "mjcf_string",
    "nutation_from_attitude",
    "paper_head",
    "parse_head",
    "replay",
    "save_head",
    "tool_axis",
    "urdf_string",
    "write_mjcf",
    "write_urdf",
    "z_platform_from_tool",
    "z_tool_from_platform",
]
