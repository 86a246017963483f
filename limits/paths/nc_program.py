"""A whole NC program checked densely: every sample of every move, against every limit.

Each move of a :class:`~powerhead.limits.paths.canonical.Program` is sampled as LinuxCNC moves
it (straight lines in world coordinates, arcs on the arc), at most ``step_mm`` of tool-tip path
and ``step_deg`` of A or B apart. Each sample gets the machine's inverse kinematics (table and
legs) and these margins, >= 0 inside:

- the 22 Table 1 rows of the head pose (m or rad, :mod:`powerhead.constraints.margins`);
- ``tx_min``, ``tx_max``, ``ty_min``, ``ty_max``: the table's travel (m);
- ``q{i}_speed``: leg_speed_max − |dq_i/dt| (m/s), and ``q{i}_accel``: leg_accel_max − |d²q_i/dt²|
  (m/s²), from the time parametrisation.

Time: each move runs at its programmed feed (rapids at the machine's rapid feed), along the
tool tip's path, or along A/B in deg/min when the tip does not move. Corners are exact stops
(G61): speeds and accelerations are those inside each move at constant feed; the ramps at a
move's start and end, which a real trajectory planner shapes, are not modelled.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from powerhead.chunks import CHUNK
from powerhead.constraints.margins import MARGIN_NAMES, margins_of
from powerhead.exceptions import InputError
from powerhead.kinematics.machine_kinematics import machine_inverse
from powerhead.limits.checks.check import Check, Unit, angle_unit
from powerhead.limits.paths.canonical import Move, Program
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
#: Smallest step accepted (mm and deg) and most samples in one program.
MIN_STEP_MM = 1e-3
MIN_STEP_DEG = 1e-3
MAX_SAMPLES = 20_000_000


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


def _move_samples(m: Move, step_mm: float, step_deg: float) -> tuple[FloatArray, float, float]:
    """(fractions (n,), tip path length mm, attitude path deg) of one move, 0 excluded."""
    s, e = np.asarray(m.start), np.asarray(m.end)
    ang = float(np.abs(e[3:] - s[3:]).max())
    if m.arc is None:
        length = float(np.linalg.norm(e[:3] - s[:3]))
    else:
        _, _, k, _, _, sweep, r0, r1 = m.arc
        length = math.hypot(0.5 * (r0 + r1) * abs(sweep), e[k] - s[k])
    n = max(1, math.ceil(length / step_mm), math.ceil(ang / step_deg))
    return np.arange(1, n + 1) / n, length, ang


def _points(m: Move, f: FloatArray) -> FloatArray:
    s, e = np.asarray(m.start), np.asarray(m.end)
    out = s[None, :] + f[:, None] * (e - s)[None, :]
    if m.arc is not None:
        i, j, _, ci, cj, sweep, r0, r1 = m.arc
        a0 = math.atan2(s[j] - cj, s[i] - ci)
        ang = a0 + f * sweep
        r = r0 + f * (r1 - r0)
        out[:, i] = ci + r * np.cos(ang)
        out[:, j] = cj + r * np.sin(ang)
    return out


def sample_program(
    program: Program, machine: Machine, step_mm: float = 1.0, step_deg: float = 0.5
) -> Samples:
    """Dense samples of every move (see the module docstring), with their times."""
    if not (math.isfinite(step_mm) and step_mm >= MIN_STEP_MM):
        raise InputError("--step-mm", step_mm, f"must be a number >= {MIN_STEP_MM} mm")
    if not (math.isfinite(step_deg) and step_deg >= MIN_STEP_DEG):
        raise InputError("--step-deg", step_deg, f"must be a number >= {MIN_STEP_DEG} deg")
    plans = []
    total = 1
    for m in program.moves:
        f, length, ang = _move_samples(m, step_mm, step_deg)
        total += f.size
        if total > MAX_SAMPLES:
            raise InputError(
                "--step-mm", step_mm, f"gives over {MAX_SAMPLES} samples: choose a larger step"
            )
        plans.append((m, f, length, ang))
    if not plans:
        raise InputError("program", None, "has no motion to check")
    ts, lines, worlds, tools, moves = [], [], [], [], []
    first = plans[0][0]
    ts.append(np.zeros(1))
    lines.append(np.array([first.line]))
    worlds.append(np.asarray(first.start)[None, :])
    tools.append(np.array([first.tool_length]))
    moves.append(np.array([-1]))
    clock = 0.0
    for k, (m, f, length, ang) in enumerate(plans):
        speed = machine.rapid_feed * 1e3 if m.kind == "rapid" else (m.feed or 0.0) / 60.0
        if speed <= 0.0 and (length > 0 or ang > 0):
            raise InputError(f"line {m.line}", m.kind, "moves with no feed rate (give an F word)")
        duration = (length if length > 1e-9 else ang) / speed if speed > 0 else 0.0
        ts.append(clock + f * duration)
        clock += duration
        lines.append(np.full(f.size, m.line))
        worlds.append(_points(m, f))
        tools.append(np.full(f.size, m.tool_length))
        moves.append(np.full(f.size, k))
    return Samples(
        np.concatenate(ts),
        np.concatenate(lines),
        np.concatenate(worlds),
        np.concatenate(tools),
        np.concatenate(moves),
    )


def _derivative(x: FloatArray, t: FloatArray, move: np.ndarray) -> FloatArray:
    """dx/dt (N, k) inside each move by differences; 0 where a sample has no neighbour."""
    out = np.zeros_like(x)
    dt = np.diff(t)
    same = (move[1:] == move[:-1]) & (dt > 0)
    with np.errstate(invalid="ignore", divide="ignore"):
        d = np.diff(x, axis=0) / dt[:, None]
    d = np.where(same[:, None], d, 0.0)
    out[1:] = d
    # A move's first sample takes its move's first difference (it starts at that speed).
    start = np.flatnonzero(~np.concatenate([[True], same])) + 1
    start = start[start < len(t) - 1]
    out[start] = d[start]
    return out


@dataclass(frozen=True)
class ProgramResult:
    """What the check of a program found.

    Attributes:
        samples: the dense samples.
        joints: (N, 5) tx, ty, q1, q2, q3 in mm.
        min_margin, binding: (N,) each sample's smallest margin and its row name.
        inside: (N,) every margin >= 0 and the pose reachable.
        worst: per row name, its smallest margin and the line where it occurs.
        per_line: per source line, its smallest margin and row.
        first_violation: the first sample outside, or None.
        duration: the program's time, s.
        checks: what the leg-length checks said, by name: accepted, rejected, false accepts.
        unmodelled: canonical calls not modelled, with their first line.
    """

    samples: Samples
    joints: FloatArray
    min_margin: FloatArray
    binding: list[str]
    inside: np.ndarray
    worst: dict[str, dict[str, Any]]
    per_line: dict[int, dict[str, Any]]
    first_violation: dict[str, Any] | None
    duration: float
    checks: dict[str, dict[str, int]] = field(default_factory=dict)
    unmodelled: dict[str, int] = field(default_factory=dict)


def check_program(
    head: Head,
    machine: Machine,
    program: Program,
    step_mm: float = 1.0,
    step_deg: float = 0.5,
    checks: dict[str, Check] | None = None,
) -> ProgramResult:
    """Check every sample of ``program`` (see the module docstring)."""
    smp = sample_program(program, machine, step_mm, step_deg)
    n = smp.t.size
    joints = np.empty((n, 5))
    reachable = np.empty(n, dtype=bool)
    table_rows = np.empty((n, 22 + 4))
    for start in range(0, n, CHUNK):
        sl = slice(start, min(start + CHUNK, n))
        inv = machine_inverse(head, machine, smp.world[sl], smp.tool_length[sl])
        joints[sl] = inv.joints
        reachable[sl] = inv.reachable
        tx, ty = inv.joints[:, 0] * 1e-3, inv.joints[:, 1] * 1e-3
        table_rows[sl] = np.column_stack(
            [
                margins_of(head, inv.head_pose).values.T,
                tx - machine.tx_min,
                machine.tx_max - tx,
                ty - machine.ty_min,
                machine.ty_max - ty,
            ]
        )
    q = joints[:, 2:] * 1e-3
    v = _derivative(q, smp.t, smp.move)
    acc = _derivative(v, smp.t, smp.move)
    values = np.column_stack(
        [table_rows, machine.leg_speed_max - np.abs(v), machine.leg_accel_max - np.abs(acc)]
    )
    safe = np.where(np.isnan(values), -np.inf, values)
    row = np.argmin(safe, axis=1)
    min_margin = safe[np.arange(n), row]
    inside = reachable & (min_margin >= 0.0)
    binding = [NC_NAMES[r] if reachable[k] else "unreachable" for k, r in enumerate(row)]
    worst = {}
    for c, name in enumerate(NC_NAMES):
        k = int(np.argmin(safe[:, c]))
        worst[name] = {"margin": float(safe[k, c]), "unit": unit_of(name), "line": int(smp.line[k])}
    per_line: dict[int, dict[str, Any]] = {}
    order = np.lexsort((min_margin, smp.line))
    lines_sorted = smp.line[order]
    firsts = order[np.concatenate([[True], lines_sorted[1:] != lines_sorted[:-1]])]
    for k in firsts:
        per_line[int(smp.line[k])] = {"margin": float(min_margin[k]), "constraint": binding[k]}
    first = None
    bad = np.flatnonzero(~inside)
    if bad.size:
        k = int(bad[0])
        first = {
            "line": int(smp.line[k]),
            "t": float(smp.t[k]),
            "world": dict(zip(("X", "Y", "Z", "A", "B"), smp.world[k].tolist(), strict=True)),
            "constraint": binding[k],
            "margin": float(min_margin[k]) if reachable[k] else None,
            "unit": unit_of(binding[k]) if reachable[k] else None,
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
        min_margin,
        binding,
        inside,
        worst,
        per_line,
        first,
        float(smp.t[-1]),
        check_counts,
        dict(program.unmodelled),
    )
