"""A whole NC program checked densely: every sample of every move, against every limit.

Each move of a :class:`~powerhead.limits.paths.canonical.Program` is sampled as LinuxCNC moves
it (straight lines in world coordinates, arcs on the arc), at most ``step_mm`` of tool-tip path
and ``step_deg`` of tool-axis turn apart (√(ΔA² + ΔB²), which bounds the turn). Each sample
gets the machine's inverse kinematics (table and legs) and these margins, >= 0 inside:

- the 22 Table 1 rows of the head pose (m or rad, :mod:`powerhead.constraints.margins`);
- ``tx_min``, ``tx_max``, ``ty_min``, ``ty_max``: the table's travel (m);
- ``q{i}_speed``: leg_speed_max − |dq_i/dt| (m/s), and ``q{i}_accel``: leg_accel_max − |d²q_i/dt²|
  (m/s²), from the time parametrisation.

Time: each move runs as LinuxCNC's planner runs it on the exported machine
(:mod:`.planner`): at its feed within the world axes' limits, with its acceleration ramps, from
rest to rest (G61; G64's blends are not modelled). A leg's speed at a sample is the mean over
the step that ends there, its acceleration the change of that speed inside one move (see
:func:`~powerhead.limits.paths.machine_kernel.machine_rows`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from powerhead.constraints.margins import MARGIN_NAMES
from powerhead.exceptions import InputError
from powerhead.limits.checks.check import Check, Unit, angle_unit
from powerhead.limits.paths.axis_limits import AxisLimits, machine_axis_limits
from powerhead.limits.paths.canonical import Program
from powerhead.limits.paths.machine_kernel import (
    N_TABLE1,
    machine_batch,
    machine_params,
    machine_rows,
)
from powerhead.limits.paths.planner import move_profile
from powerhead.robot.head import Head
from powerhead.robot.machine import Machine
from powerhead.types import FloatArray

#: Names of the machine's rows after the 22 Table 1 rows.
MACHINE_NAMES = (
    "tx_min",
    "tx_max",
    "ty_min",
    "ty_max",
    *(f"q{i}_speed" for i in (1, 2, 3)),
    *(f"q{i}_accel" for i in (1, 2, 3)),
)
NC_NAMES = (*MARGIN_NAMES, *MACHINE_NAMES)
#: The Table 1 rows in metres and in radians.
_LENGTH_ROWS = [k for k, name in enumerate(MARGIN_NAMES) if angle_unit(name) == "m"]
_ANGLE_ROWS = [k for k, name in enumerate(MARGIN_NAMES) if angle_unit(name) == "rad"]
#: The verdict on a tool-length change (G43, G49) with the tool axis tilted.
TOOL_AT_TILT = "tool length changed at a tilt"
#: Smallest step accepted (mm and deg) and most samples in one program.
MIN_STEP_MM = 1e-3
MIN_STEP_DEG = 1e-3
MAX_SAMPLES = 4_000_000
#: Samples per block of the compiled kernel (bounded memory for the margins).
_BLOCK = 262_144


def unit_of(name: str) -> Unit:
    """The unit of an NC margin: m, rad, m/s or m/s²."""
    if name.endswith("_speed"):
        return "m/s"
    if name.endswith("_accel"):
        return "m/s2"
    return angle_unit(name)


@dataclass(frozen=True)
class Samples:
    """Dense samples of a program: (N,) time t (s) and source line, (N, 5) world X Y Z A B."""

    t: FloatArray
    line: np.ndarray
    world: FloatArray
    tool_length: FloatArray
    move: np.ndarray


def sample_program(
    program: Program,
    limits: AxisLimits,
    step_mm: float = 1.0,
    step_deg: float = 0.5,
) -> Samples:
    """Dense samples of every move (see the module docstring), with their times by LinuxCNC's
    planner (:mod:`.planner`) under the world axes' ``limits``."""
    if not (math.isfinite(step_mm) and step_mm >= MIN_STEP_MM):
        raise InputError("--step-mm", step_mm, f"must be a number >= {MIN_STEP_MM} mm")
    if not (math.isfinite(step_deg) and step_deg >= MIN_STEP_DEG):
        raise InputError("--step-deg", step_deg, f"must be a number >= {MIN_STEP_DEG} deg")
    if not program.moves:  # the machine stands where it is: that pose is what is checked
        here = np.array([program.start], dtype=float)
        return Samples(np.zeros(1), np.zeros(1, dtype=np.int64), here, np.zeros(1), np.array([-1]))
    mv = program.arrays
    start, end, arc, plane = mv["start"], mv["end"], mv["arc"], mv["plane"]
    is_arc = ~np.isnan(arc[:, 2])
    delta = end - start
    # The tool axis turns by at most √(ΔA² + ΔB²) (|dw|² = dα² + cos²α·dβ²).
    ang = np.linalg.norm(delta[:, 3:], axis=1)
    axis_move = np.take_along_axis(delta, plane[:, 2:3], axis=1)[:, 0]
    length = np.where(
        is_arc,
        np.hypot(0.5 * (arc[:, 3] + arc[:, 4]) * np.abs(arc[:, 2]), axis_move),
        np.linalg.norm(delta[:, :3], axis=1),
    )
    if not (np.isfinite(length).all() and np.isfinite(ang).all()):
        k = int(np.flatnonzero(~np.isfinite(length + ang))[0])
        raise InputError(f"line {int(mv['line'][k])}", None, "moves to a non-finite position")
    per_move = np.maximum(1.0, np.maximum(np.ceil(length / step_mm), np.ceil(ang / step_deg)))
    if 1 + per_move.sum() > MAX_SAMPLES:
        raise InputError(
            "--step-mm", step_mm, f"gives over {MAX_SAMPLES} samples: choose a larger step"
        )
    n_move = per_move.astype(np.int64)
    profile = move_profile(
        start,
        end,
        arc,
        plane,
        mv["rapid"],
        mv["feed"],
        mv["feed_angular"],
        mv["exact_stop"],
        limits,
    )
    still = profile.speed <= 0.0
    if (still & (profile.length > 0.0)).any():
        k = int(np.flatnonzero(still & (profile.length > 0.0))[0])
        raise InputError(
            f"line {int(mv['line'][k])}", "feed", "moves with no feed rate (give an F word)"
        )
    duration = profile.duration
    t0 = np.concatenate([[0.0], np.cumsum(duration)[:-1]])
    # Sample k of move m sits at fraction (k + 1) / n_m of it.
    idx = np.repeat(np.arange(len(n_move)), n_move)
    first = np.concatenate([[0], np.cumsum(n_move)[:-1]])
    f = (np.arange(idx.size) - first[idx] + 1) / n_move[idx]
    world = start[idx] + f[:, None] * delta[idx]
    arc_rows = np.flatnonzero(is_arc[idx])
    if arc_rows.size:
        m = idx[arc_rows]
        i, j = plane[m, 0], plane[m, 1]
        ci, cj, sweep, r0, r1 = arc[m].T
        s_i, s_j = start[m, i], start[m, j]
        a0 = np.arctan2(s_j - cj, s_i - ci)
        fa = f[arc_rows]
        r = r0 + fa * (r1 - r0)
        world[arc_rows, i] = ci + r * np.cos(a0 + fa * sweep)
        world[arc_rows, j] = cj + r * np.sin(a0 + fa * sweep)
    return Samples(
        np.concatenate([[0.0], t0[idx] + profile.time_at(idx, f)]),
        np.concatenate([mv["line"][:1], mv["line"][idx]]),
        np.vstack([start[:1], world]),
        np.concatenate([mv["tool"][:1], mv["tool"][idx]]),
        np.concatenate([[-1], idx]),
    )


@dataclass(frozen=True)
class PerLine:
    """Each source line's smallest margin: lines (L,), margins (L,), their rows' names (L,)."""

    line: np.ndarray
    margin: FloatArray
    constraint: np.ndarray

    def as_dict(self) -> dict[int, dict[str, Any]]:
        """{line: {"margin": m, "constraint": name}}, lines in order."""
        return {
            ln: {"margin": m, "constraint": b}
            for ln, m, b in zip(
                self.line.tolist(), self.margin.tolist(), self.constraint.tolist(), strict=True
            )
        }


@dataclass(frozen=True)
class ProgramResult:
    """What the check of a program found.

    Attributes:
        samples: the dense samples.
        joints: (N, 5) tx, ty, q1, q2, q3 in mm.
        leg_speed, leg_accel: (N, 3) each leg's speed (m/s) and acceleration (m/s²).
        min_margin, binding: (N,) each sample's smallest margin and its row name
            ("unreachable" where the pose has no head pose).
        inside: (N,) every margin >= 0 and the pose reachable.
        length_margin, angle_margin: (N,) each sample's smallest Table 1 margin in metres
            (stroke, δ, z_tool) and in radians (revolute, α, β); -inf where unreachable.
        worst: per row name, its smallest margin and the line where it occurs.
        per_line: per source line, its smallest margin and row.
        first_violation: the first sample outside, or None.
        duration: the program's time, s.
        checks: what the leg-length checks said, by name: accepted, rejected, false accepts.
        unmodelled: canonical calls not modelled, with their first line.
    """

    samples: Samples
    joints: FloatArray
    leg_speed: FloatArray
    leg_accel: FloatArray
    min_margin: FloatArray
    binding: np.ndarray
    inside: np.ndarray
    worst: dict[str, dict[str, Any]]
    per_line: PerLine
    first_violation: dict[str, Any] | None
    duration: float
    checks: dict[str, dict[str, int]] = field(default_factory=dict)
    unmodelled: dict[str, int] = field(default_factory=dict)
    length_margin: FloatArray = field(default_factory=lambda: np.empty(0))
    angle_margin: FloatArray = field(default_factory=lambda: np.empty(0))


def check_program(
    head: Head,
    machine: Machine,
    program: Program,
    step_mm: float = 1.0,
    step_deg: float = 0.5,
    checks: dict[str, Check] | None = None,
    limits: AxisLimits | None = None,
) -> ProgramResult:
    """Check every sample of ``program`` (see the module docstring), timed with the world
    axes' ``limits`` (default: the exported machine's, :func:`machine_axis_limits`)."""
    smp = sample_program(program, limits or machine_axis_limits(head, machine), step_mm, step_deg)
    n = smp.t.size
    joints = np.empty((n, 5))
    reachable = np.empty(n, dtype=bool)
    min_margin = np.empty(n)
    length_margin, angle_margin = np.empty(n), np.empty(n)
    row = np.empty(n, dtype=np.intp)
    col_min = np.full(len(NC_NAMES), np.inf)
    col_at = np.zeros(len(NC_NAMES), dtype=np.intp)

    def fold_rows(sl: slice, safe: FloatArray, offset: int) -> None:
        """Keep, per margin row of ``safe`` (k, n), its smallest value so far and its sample."""
        at = np.argmin(safe, axis=1)
        got = safe[np.arange(safe.shape[0]), at]
        cols = slice(offset, offset + safe.shape[0])
        improve = got < col_min[cols]
        col_min[cols] = np.where(improve, got, col_min[cols])
        col_at[cols] = np.where(improve, at + sl.start, col_at[cols])

    params = machine_params(head)
    margins = np.empty((N_TABLE1, min(n, _BLOCK)))
    for start in range(0, n, _BLOCK):
        sl = slice(start, min(start + _BLOCK, n))
        c = sl.stop - sl.start
        machine_batch(
            params,
            head.a,
            head.e,
            head.limits.q_min,
            machine.z_zero,
            np.ascontiguousarray(smp.world[sl]),
            np.ascontiguousarray(smp.tool_length[sl]),
            joints[sl],
            margins[:, :c],
            reachable[sl],
            min_margin[sl],
            row[sl],
        )
        fold_rows(sl, margins[:, :c], 0)
        length_margin[sl] = margins[_LENGTH_ROWS, :c].min(axis=0)
        angle_margin[sl] = margins[_ANGLE_ROWS, :c].min(axis=0)
    q = joints[:, 2:] * 1e-3
    v, acc = np.empty((n, 3)), np.empty((n, 3))
    machine_limits = np.array(
        [
            machine.tx_min,
            machine.tx_max,
            machine.ty_min,
            machine.ty_max,
            machine.leg_speed_max,
            machine.leg_accel_max,
        ]
    )
    machine_rows(
        joints, smp.t, smp.move, machine_limits, min_margin, row, col_min, col_at, N_TABLE1, v, acc
    )
    inside = reachable & (min_margin >= 0.0)
    binding = np.where(reachable, np.asarray(NC_NAMES)[row], "unreachable")
    # A tool length that changes while the tool axis is tilted would move the legs at once: the
    # exported machine's kinematics refuse it and motion stops there.
    change = np.flatnonzero(np.diff(smp.tool_length) != 0.0) + 1
    if change.size:
        alpha, beta = np.radians(smp.world[change - 1, 3]), np.radians(smp.world[change - 1, 4])
        tilt = np.sqrt(np.maximum(2.0 - 2.0 * np.cos(alpha) * np.cos(beta), 0.0))
        shift = np.abs(np.diff(smp.tool_length)[change - 1]) * tilt
        refused = change[shift > 1e-6]
        inside[refused] = False
        binding = binding.astype(f"<U{max(len(TOOL_AT_TILT), binding.dtype.itemsize // 4)}")
        binding[refused] = TOOL_AT_TILT
    worst = {
        name: {
            "margin": float(col_min[c]),
            "unit": unit_of(name),
            "line": int(smp.line[col_at[c]]),
        }
        for c, name in enumerate(NC_NAMES)
    }
    order = np.lexsort((min_margin, smp.line))
    lines_sorted = smp.line[order]
    firsts = order[np.concatenate([[True], lines_sorted[1:] != lines_sorted[:-1]])]
    per_line = PerLine(smp.line[firsts], min_margin[firsts], binding[firsts])
    first = None
    bad = np.flatnonzero(~inside)
    if bad.size:
        k = int(bad[0])
        first = {
            "line": int(smp.line[k]),
            "t": float(smp.t[k]),
            "world": dict(zip(("X", "Y", "Z", "A", "B"), smp.world[k].tolist(), strict=True)),
            "constraint": str(binding[k]),
            "margin": float(min_margin[k]) if reachable[k] and binding[k] != TOOL_AT_TILT else None,
            "unit": unit_of(str(binding[k]))
            if reachable[k] and binding[k] != TOOL_AT_TILT
            else None,
        }
    check_counts: dict[str, dict[str, int]] = {}
    for name, check in (checks or {}).items():
        accepted = check.inside(np.ascontiguousarray(q))
        check_counts[name] = {
            "accepted": int(accepted.sum()),
            "rejected": int((~accepted).sum()),
            "false_accepts": int((accepted & ~inside).sum()),
            "false_rejects": int((~accepted & inside).sum()),
        }
    return ProgramResult(
        smp,
        joints,
        v,
        acc,
        min_margin,
        binding,
        inside,
        worst,
        per_line,
        first,
        float(smp.t[-1]),
        check_counts,
        dict(program.unmodelled),
        length_margin,
        angle_margin,
    )
