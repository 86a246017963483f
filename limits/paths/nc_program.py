"""A whole NC program checked densely: every sample of every move, against every limit.

Each move of a :class:`~powerhead.limits.paths.canonical.Program` is sampled as LinuxCNC moves
it (straight lines in world coordinates, arcs on the arc), at most ``step_mm`` of tool-tip path
and ``step_deg`` of tool-axis turn apart (√(ΔA² + ΔB²), which bounds the turn). Each sample
gets the machine's inverse kinematics (table and legs) and these margins, >= 0 inside:

- the 22 Table 1 rows of the head pose (m or rad, :mod:`powerhead.constraints.margins`);
- ``tx_min``, ``tx_max``, ``ty_min``, ``ty_max``: the table's travel (m);
- ``q{i}_speed``: leg_speed_max − |dq_i/dt| (m/s), and ``q{i}_accel``: leg_accel_max − |d²q_i/dt²|
  (m/s²), from the time parametrisation.

Time and path: each move runs as LinuxCNC's planner runs it on the exported machine
(:mod:`.planner`): at its feed within the world axes' limits, with its acceleration ramps, and
the moves join as the planner joins them (:mod:`.blending`: exact stops, blend arcs, tangent
joins, parabolic blends, where the machine is at the sum of two moves and the samples are taken
on a time grid as fine as the steps). The samples are in time order. A leg's speed at a sample
is the mean over the step that ends there, its acceleration the change of that speed inside one
motion (moves joined without a stop; see
:func:`~powerhead.limits.paths.machine_kernel.machine_rows`).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from powerhead.constraints.margins import MARGIN_NAMES
from powerhead.exceptions import InputError, PlannerError
from powerhead.kernels import run_small
from powerhead.limits.checks.check import Check, Unit, margin_unit
from powerhead.limits.paths.axis_limits import AxisLimits, machine_axis_limits
from powerhead.limits.paths.blending import Elements, plan_elements
from powerhead.limits.paths.canonical import Program
from powerhead.limits.paths.machine_kernel import (
    N_TABLE1,
    machine_batch,
    machine_params,
    machine_rows,
)
from powerhead.limits.paths.planner import MIN_DISPLACEMENT, move_profile
from powerhead.margin_rule import smallest_rows
from powerhead.robot.as_built import AsBuiltHead, drawing_of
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
_LENGTH_ROWS = [k for k, name in enumerate(MARGIN_NAMES) if margin_unit(name) == "m"]
_ANGLE_ROWS = [k for k, name in enumerate(MARGIN_NAMES) if margin_unit(name) == "rad"]
#: The verdict on a tool-length change (G43, G49) with the tool axis tilted.
TOOL_AT_TILT = "tool length changed at a tilt"
#: The fractions of the braking way at which the guard tests the legs.
_WAY_FRACTIONS = np.array([0.25, 0.5, 0.75, 1.0])
#: Up to this many of the guard's leg triples are judged by numpy while numba is off.
PYTHON_WAY_POINTS = 4 * 8192  # four per sample, up to PYTHON_SAMPLES


@dataclass(frozen=True)
class Braking:
    """The stop rule of the exported machine's guard
    (:mod:`~powerhead.limits.controller.machine_guard_kernel`), for the check to predict where
    it stops a program.

    Attributes:
        axis_accel: the world axes' MAX_ACCELERATION, X, Y, Z in mm/s², A, B in deg/s².
        latency: s from a sample to the planner braking.
        brake_fraction: the fraction of an axis's acceleration the planner brakes with.
        still_speed: leg speed below which a leg is at rest, m/s.
    """

    axis_accel: tuple[float, float, float, float, float]
    latency: float
    brake_fraction: float
    still_speed: float


@dataclass(frozen=True)
class MachineGuard:
    """The exported machine's guard, for the check to predict where it stops a program.

    Attributes:
        p: the head's exact-check vector (the drawing's, or a head as built's: on the legs'
            readings; :func:`~powerhead.limits.checks.head_kernel.head_decide`), the guard's.
        braking: its stop rule.
        reference: the same exact check's numpy form (its ``margins``), which decides as the
            kernel does: it judges a few leg triples while numba is off (numba's start-up
            would cost more than the kernel saves).
    """

    p: FloatArray
    braking: Braking
    reference: Any

    def stops_on_way(self, legs: FloatArray, speed: FloatArray, reach: FloatArray) -> np.ndarray:
        """(N,) whether legs (N, 3), m, moving at ``speed`` (N, 3), m/s, leave the guard's
        protected set at legs + speed·(f·``reach``), ``reach`` (N,) s, for some f of the way
        fractions: by numpy and :meth:`inside` for a few while numba is off, else by one
        compiled pass that tests the fractions in turn."""
        from powerhead.kernels import is_on
        from powerhead.limits.checks.head_kernel import head_way_stops

        if not is_on() and legs.shape[0] * _WAY_FRACTIONS.size <= PYTHON_WAY_POINTS:
            way = np.concatenate([legs + speed * (f * reach)[:, None] for f in _WAY_FRACTIONS])
            ok = np.asarray(self.reference.margins(way).inside, dtype=bool)
            return np.asarray(~ok.reshape(_WAY_FRACTIONS.size, legs.shape[0]).all(axis=0))
        out = np.empty(legs.shape[0], dtype=np.bool_)
        head_way_stops(self.p, np.ascontiguousarray(legs, dtype=float),
                       np.ascontiguousarray(speed, dtype=float),
                       np.ascontiguousarray(reach, dtype=float), _WAY_FRACTIONS, out)  # fmt: skip
        return out


def guard_stops(
    guard: MachineGuard, t: FloatArray, world: FloatArray, legs: FloatArray, speed: FloatArray,
    inside: np.ndarray,
) -> np.ndarray:  # fmt: skip
    """(N,) where the machine's guard stops: an inside sample whose legs ``legs`` (N, 3; m)
    move (``speed``, m/s, faster than at rest) and, moved on by speed·(latency + T/2)·f for
    f = 1/4 … 1, leave the protected set by ``guard``'s decision (the head's exact check), with
    T = max_j |ẋ_j| / (κ·A_j) the planner's time to stop the world axes ``world`` (N, 5) moving
    at their backward differences over ``t`` (s): the guard's own rule, at the samples."""
    n = t.size
    stops = np.zeros(n, dtype=bool)
    if n < 2:
        return stops
    dt = np.diff(t)
    with np.errstate(divide="ignore", invalid="ignore"):
        rate = np.abs(np.diff(world, axis=0)) / dt[:, None]
    accel = guard.braking.brake_fraction * np.asarray(guard.braking.axis_accel, dtype=float)
    stop_time = np.concatenate([[0.0], np.where(dt > 0, (rate / accel).max(axis=1), 0.0)])
    moving = inside & (np.abs(speed) > guard.braking.still_speed).any(axis=1)
    moving[0] = False
    idx = np.flatnonzero(moving & np.isfinite(stop_time))
    if idx.size == 0:
        return stops
    reach = guard.braking.latency + 0.5 * stop_time[idx]
    stops[idx[guard.stops_on_way(legs[idx], speed[idx], reach)]] = True
    return stops


#: Smallest step accepted (mm and deg) and most samples in one program.
MIN_STEP_MM = 1e-3
MIN_STEP_DEG = 1e-3
MAX_SAMPLES = 4_000_000
#: Up to this many samples the kernels run as plain Python: about 0.15 ms a sample, against
#: numba's start-up of about 1.5 s in each process (:func:`powerhead.kernels.run_small`).
PYTHON_SAMPLES = 8192
#: Samples per block of the compiled kernel (bounded memory for the margins).
_BLOCK = 262_144


#: The units of the machine's rows.
MACHINE_UNITS: dict[str, Unit] = {
    **dict.fromkeys(("tx_min", "tx_max", "ty_min", "ty_max"), "m"),
    **{f"q{i}_speed": "m/s" for i in (1, 2, 3)},
    **{f"q{i}_accel": "m/s2" for i in (1, 2, 3)},
}


def unit_of(name: str) -> Unit:
    """The unit of an NC margin as declared: the Table 1 rows' and the machine's."""
    return margin_unit(name, MACHINE_UNITS)


@dataclass(frozen=True)
class Samples:
    """Dense samples of a program, in time order: (N,) time t (s) and source line, (N, 5)
    world X Y Z A B, (N,) tool length (mm), the move each belongs to, and its motion (moves
    joined without a stop are one motion). Between two consecutive samples the tool tip moves at
    most ``step_mm`` and the axis turns at most ``step_deg``, and the path stays within
    ``sag_mm`` (XYZ) and ``sag_deg`` (A, B) of the chord between them: r(1 − cos(Δφ/2)) on an
    arc of radius r (G2/G3 and blend arcs) whose samples are Δφ apart, |a|·Δt²/8 in a parabolic
    blend of acceleration a whose samples are Δt apart, 0 on straight moves."""

    t: FloatArray
    line: np.ndarray
    world: FloatArray
    tool_length: FloatArray
    move: np.ndarray
    motion: np.ndarray
    step_mm: float = 1.0
    step_deg: float = 0.5
    sag_mm: float = 0.0
    sag_deg: float = 0.0


def _move_geometry(
    program: Program,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Per move: its length in mm and its tool-axis turn bound in deg (√(ΔA² + ΔB²)), and the
    unit XYZ directions where it starts and ends (zero for a move of A and B alone)."""
    mv = program.arrays
    start, end, arc, plane = mv["start"], mv["end"], mv["arc"], mv["plane"]
    is_arc = ~np.isnan(arc[:, 2])
    delta = end - start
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
    with np.errstate(invalid="ignore", divide="ignore"):
        u = delta[:, :3] / length[:, None]
    u = np.where(length[:, None] > MIN_DISPLACEMENT, u, 0.0)
    u_start, u_end = u.copy(), u.copy()
    arcs = np.flatnonzero(is_arc)
    if arcs.size:
        i, j, ax = plane[arcs, 0], plane[arcs, 1], plane[arcs, 2]
        ci, cj, sweep, r0, r1 = arc[arcs].T
        a0 = np.arctan2(start[arcs, j] - cj, start[arcs, i] - ci)
        sign = np.sign(sweep)
        for which, ang_k, r in ((u_start, a0, r0), (u_end, a0 + sweep, r1)):
            t = np.zeros((arcs.size, 3))
            rows = np.arange(arcs.size)
            t[rows, i] = -sign * r * np.sin(ang_k)
            t[rows, j] = sign * r * np.cos(ang_k)
            t[rows, ax] = axis_move[arcs] / np.maximum(np.abs(sweep), 1e-300)
            t[rows, i] += (r1 - r0) / np.maximum(np.abs(sweep), 1e-300) * np.cos(ang_k)
            t[rows, j] += (r1 - r0) / np.maximum(np.abs(sweep), 1e-300) * np.sin(ang_k)
            which[arcs] = t / np.maximum(np.linalg.norm(t, axis=1), 1e-300)[:, None]
    return length, ang, u_start, u_end


def _points(
    program: Program, el: Elements, e: np.ndarray, s: FloatArray, move_len: FloatArray
) -> FloatArray:
    """World X Y Z A B (K, 5) of the points ``s`` (K,) along elements ``e`` (K,)."""
    mv = program.arrays
    start, end, arc, plane = mv["start"], mv["end"], mv["arc"], mv["plane"]
    m = el.move[e]
    with np.errstate(invalid="ignore", divide="ignore"):
        f = np.where(move_len[m] > 0, (el.s0[e] + s) / move_len[m], 1.0)
    world = start[m] + f[:, None] * (end[m] - start[m])
    rows = np.flatnonzero(~np.isnan(arc[m, 2]) & ~el.arc[e])
    if rows.size:
        mm = m[rows]
        i, j = plane[mm, 0], plane[mm, 1]
        ci, cj, sweep, r0, r1 = arc[mm].T
        a0 = np.arctan2(start[mm, j] - cj, start[mm, i] - ci)
        fa = f[rows]
        r = r0 + fa * (r1 - r0)
        world[rows, i] = ci + r * np.cos(a0 + fa * sweep)
        world[rows, j] = cj + r * np.sin(a0 + fa * sweep)
    rows = np.flatnonzero(el.arc[e])
    if rows.size:
        ee = e[rows]
        phi = s[rows] / el.radius[ee]
        world[rows, :3] = el.centre[ee] + el.radius[ee, None] * (
            np.cos(phi)[:, None] * el.e1[ee] + np.sin(phi)[:, None] * el.e2[ee]
        )
        world[rows, 3:] = end[m[rows], 3:]
    return world


def sample_program(
    program: Program,
    limits: AxisLimits,
    step_mm: float = 1.0,
    step_deg: float = 0.5,
) -> Samples:
    """Dense samples of the path the machine takes (see the module docstring), with their times
    by LinuxCNC's planner (:mod:`.planner`, :mod:`.blending`) under the world axes' ``limits``."""
    if not (math.isfinite(step_mm) and step_mm >= MIN_STEP_MM):
        raise InputError("--step-mm", step_mm, f"must be a number >= {MIN_STEP_MM} mm")
    if not (math.isfinite(step_deg) and step_deg >= MIN_STEP_DEG):
        raise InputError("--step-deg", step_deg, f"must be a number >= {MIN_STEP_DEG} deg")
    if not program.count:  # the machine stands where it is: that pose is what is checked
        here = np.array([program.start], dtype=float)
        none = np.array([-1])
        return Samples(
            np.zeros(1), np.zeros(1, dtype=np.int64), here, np.zeros(1), none, none,
            step_mm, step_deg,
        )  # fmt: skip
    mv = program.arrays
    start, end, arc, plane = mv["start"], mv["end"], mv["arc"], mv["plane"]
    mm, ang, u_start, u_end = _move_geometry(program)
    profile = move_profile(
        start, end, arc, plane, mv["rapid"], mv["feed"], mv["feed_angular"], limits
    )
    still = profile.speed <= 0.0
    if (still & (profile.length > 0.0)).any():
        k = int(np.flatnonzero(still & (profile.length > 0.0))[0])
        raise InputError(
            f"line {int(mv['line'][k])}", "feed", "moves with no feed rate (give an F word)"
        )
    per_move = np.maximum(1.0, np.maximum(np.ceil(mm / step_mm), np.ceil(ang / step_deg)))
    if 1 + 2 * per_move.sum() > MAX_SAMPLES:
        raise InputError(
            "--step-mm", step_mm, f"gives over {MAX_SAMPLES} samples: choose a larger step"
        )
    # The moves that move, and what lies between each and the previous one that moves.
    moving = np.flatnonzero(profile.length > 0.0)
    stops = np.cumsum(mv["stop_before"] | (mv["dwell"] > 0.0))
    dwells = np.cumsum(mv["dwell"])
    prev = np.concatenate([[-1], moving[:-1]])
    stop_between = np.asarray(
        stops[moving] - np.where(prev >= 0, stops[np.maximum(prev, 0)], 0) > 0, dtype=bool
    )
    dwell = dwells[moving] - np.where(prev >= 0, dwells[np.maximum(prev, 0)], 0.0)
    joined = ~mv["exact_stop"][moving] & np.concatenate([~stop_between[1:], [False]])
    rotary = (np.abs(end - start)[moving, 3:] > MIN_DISPLACEMENT).any(axis=1)
    el = plan_elements(
        profile.length[moving], profile.speed[moving], profile.limit[moving],
        profile.accel[moving], u_start[moving], u_end[moving], end[moving, :3], rotary,
        ~np.isnan(arc[moving, 2]), mv["rapid"][moving], ~mv["exact_stop"][moving], joined,
        mv["tolerance"][moving], dwell,
        limits.acceleration[:3], limits.velocity[:3],
    )  # fmt: skip
    el = dataclasses.replace(el, move=moving[el.move])
    timed = np.isfinite(el.t0) & np.isfinite(el.duration) & np.isfinite(el.vp)
    if not timed.all():  # never sample a path whose timing is not known
        k = int(np.flatnonzero(~timed)[0])
        raise PlannerError(
            f"the planner model has no timing for line {int(mv['line'][el.move[k]])}"
        )
    move_len = profile.length
    # Each element's share of its move in mm and deg (a blend arc: its length in mm).
    share = np.where(el.arc, 0.0, el.length / np.where(move_len[el.move] > 0, move_len[el.move], 1))
    el_mm = np.where(el.arc, el.length, share * mm[el.move])
    el_deg = share * ang[el.move]
    n_el = np.maximum(1, np.maximum(np.ceil(el_mm / step_mm), np.ceil(el_deg / step_deg))).astype(
        np.int64
    )
    idx = np.repeat(np.arange(n_el.size), n_el)
    first = np.concatenate([[0], np.cumsum(n_el)[:-1]])
    s = (np.arange(idx.size) - first[idx] + 1) / n_el[idx] * el.length[idx]
    t = el.t0[idx] + el.time_at(idx, s)
    world = _points(program, el, idx, s, move_len)
    # Parabolic blends: while both elements run, the machine is at the sum of their
    # displacements; samples there are taken on a time grid as fine as the steps promise.
    p = np.flatnonzero(el.overlap_next)
    q = p + 1
    lo, hi = el.t0[q], el.t0[p] + el.duration[p]
    starts_in = np.zeros(el.move.size, dtype=bool)
    starts_in[q] = True
    blend_lo = np.full(el.move.size, np.inf)
    blend_lo[p] = lo
    blend_hi = np.full(el.move.size, -np.inf)
    blend_hi[q] = hi
    keep = ~((t > blend_lo[idx]) | (starts_in[idx] & (t <= blend_hi[idx])))
    run_p = el.length[p] - el.distance_at(p, lo - el.t0[p])
    run_q = el.distance_at(q, hi - el.t0[q])
    fp = run_p / np.maximum(el.length[p], 1e-300)
    fq = run_q / np.maximum(el.length[q], 1e-300)
    k = np.maximum(
        1,
        np.maximum(
            np.ceil((fp * el_mm[p] + fq * el_mm[q]) / step_mm),
            np.ceil((fp * el_deg[p] + fq * el_deg[q]) / step_deg),
        ),
    ).astype(np.int64)
    which = np.repeat(np.arange(p.size), k)
    into = np.arange(which.size) - np.concatenate([[0], np.cumsum(k)[:-1]])[which] + 1
    tk = lo[which] + (hi - lo)[which] * into / k[which]
    ep, eq = p[which], q[which]
    wp = _points(program, el, ep, el.distance_at(ep, tk - el.t0[ep]), move_len)
    wq = _points(program, el, eq, el.distance_at(eq, tk - el.t0[eq]), move_len)
    q0 = _points(program, el, eq, np.zeros(eq.size), move_len)
    # How far the path strays from the chords between samples (see Samples): on the arcs
    # (G2/G3 pieces and blend arcs) by their radius and the turn between samples, in the
    # parabolic blends by their acceleration and the time between samples.
    on_arc = ~np.isnan(arc[el.move, 2]) & ~el.arc
    radius = np.concatenate(
        [np.maximum(arc[el.move[on_arc], 3], arc[el.move[on_arc], 4]), el.radius[el.arc]]
    )
    turn = np.concatenate(
        [
            np.abs(arc[el.move[on_arc], 2]) * share[on_arc] / n_el[on_arc],
            el.length[el.arc] / (el.radius[el.arc] * n_el[el.arc]),
        ]
    )
    sag_mm = float(np.max(radius * (1.0 - np.cos(0.5 * turn)), initial=0.0))
    unit = (end - start) / np.where(move_len > 0, move_len, 1.0)[:, None]
    accel = -el.accel[p, None] * unit[el.move[p]] + el.slope[q, None] * unit[el.move[q]]
    strays = ((hi - lo) / k) ** 2 / 8
    sag_mm = max(sag_mm, float(np.max(np.linalg.norm(accel[:, :3], axis=1) * strays, initial=0)))
    sag_deg = float(np.max(np.linalg.norm(accel[:, 3:], axis=1) * strays, initial=0.0))
    # Moves that do not move stand at their end point when the planner reaches them.
    still_moves = np.flatnonzero(profile.length <= 0.0)
    reached = np.searchsorted(el.move, still_moves)
    t_still = np.where(
        reached < el.move.size,
        el.t0[np.minimum(reached, el.move.size - 1)],
        el.t0[-1] + el.duration[-1] if el.move.size else 0.0,
    )
    # Every sample in time order: the elements' own, the blends', the standing moves'.
    t_all = np.concatenate([t[keep], tk, t_still])
    order = np.argsort(t_all, kind="stable")
    in_blend = np.where(tk < 0.5 * (lo + hi)[which], ep, eq)
    move_of = np.concatenate([el.move[idx[keep]], el.move[in_blend], still_moves])[order]
    t_sorted = t_all[order]
    w_sorted = np.vstack([world[keep], wp + wq - q0, end[still_moves]])[order]
    # Joined moves are one motion (speeds and accelerations run on across their joins).
    chain = np.zeros(program.count, dtype=np.int64)
    chain[moving] = np.concatenate([[0], np.cumsum(~joined[:-1])]) + 1
    chain = np.maximum.accumulate(chain)
    return Samples(
        np.concatenate([[0.0], t_sorted]),
        np.concatenate([mv["line"][:1], mv["line"][move_of]]),
        np.vstack([start[:1], w_sorted]),
        np.concatenate([mv["tool"][:1], mv["tool"][move_of]]),
        np.concatenate([[-1], move_of]),
        np.concatenate([[-1], chain[move_of]]),
        step_mm,
        step_deg,
        sag_mm,
        sag_deg,
    )


@dataclass(frozen=True)
class PerLine:
    """Each source line's smallest margin: lines (L,), margins (L,), their rows' names (L,)."""

    line: np.ndarray
    margin: FloatArray
    constraint: np.ndarray

    def as_dict(self) -> dict[int, dict[str, Any]]:
        """{line: {"margin": m, "constraint": name}}, lines in order; a margin that is not
        finite (an unreachable line's −inf, an unknown NaN) is None."""
        margin = self.margin.astype(object)
        margin[~np.isfinite(self.margin)] = None
        return {
            ln: {"margin": m, "constraint": b}
            for ln, m, b in zip(
                self.line.tolist(), margin.tolist(), self.constraint.tolist(), strict=True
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
        guard_stop: where the exported machine's guard stops the program first (line, t,
            world), up to its first sample outside: inside, but moving so fast toward a limit
            that the legs would leave within their braking way; None when it does not, or
            when the check was not given the guard.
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
    guard_stop: dict[str, Any] | None = None


def check_program(
    head: Head | AsBuiltHead,
    machine: Machine,
    program: Program,
    step_mm: float = 1.0,
    step_deg: float = 0.5,
    checks: dict[str, Check] | None = None,
    limits: AxisLimits | None = None,
    guard: MachineGuard | None = None,
) -> ProgramResult:
    """Check every sample of ``program`` (see the module docstring), timed with the world
    axes' ``limits`` (default: the exported machine's, :func:`machine_axis_limits`). A head as
    built is checked by its own kinematics and margins (the legs: its readings). With
    ``guard`` (the head's exact check and the machine guard's stop rule), where the exported
    machine's guard stops the program first (``guard_stop``, :func:`guard_stops`)."""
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
    small = n <= PYTHON_SAMPLES
    margins = np.empty((N_TABLE1, min(n, _BLOCK)))
    for start in range(0, n, _BLOCK):
        sl = slice(start, min(start + _BLOCK, n))
        c = sl.stop - sl.start
        run_small(
            machine_batch,
            small,
            params,
            drawing_of(head).a,
            drawing_of(head).e,
            drawing_of(head).limits.q_min,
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
        length_margin[sl] = smallest_rows(margins[_LENGTH_ROWS, :c])[1]
        angle_margin[sl] = smallest_rows(margins[_ANGLE_ROWS, :c])[1]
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
    run_small(
        machine_rows,
        small,
        joints,
        smp.t,
        smp.motion,
        machine_limits,
        min_margin,
        row,
        col_min,
        col_at,
        N_TABLE1,
        v,
        acc,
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
    stop = None
    if guard is not None:
        # Where the machine's guard stops the program first, up to the first sample outside.
        upto = n if first is None else int(bad[0]) + 1
        stopped = guard_stops(guard, smp.t[:upto], smp.world[:upto], q[:upto], v[:upto],
                              inside[:upto])  # fmt: skip
        if stopped.any():
            k = int(np.flatnonzero(stopped)[0])
            stop = {
                "line": int(smp.line[k]),
                "t": float(smp.t[k]),
                "world": dict(zip(("X", "Y", "Z", "A", "B"), smp.world[k].tolist(), strict=True)),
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
        stop,
    )
