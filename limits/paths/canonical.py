"""Canonical machining calls (LinuxCNC's canonical interface) → the moves of a program.

An interpreter adapter (``powerhead.app.rs274``) yields :class:`CanonicalCall` values; this module
turns them into :class:`Move` values in the world coordinates of the machine (X, Y, Z in mm of
the work frame, A, B in degrees), as LinuxCNC moves them:

- positions are program coordinates in the current length units (``USE_LENGTH_UNITS``), to which
  the G5x and G92 offsets (``SET_G5X_OFFSET``, ``SET_G92_OFFSET``) are added; an offset is given
  in the units in force when it is set and keeps its length when the units change (the
  interpreter sends no new offset after G20 or G21);
- the first move starts where the machine stands (``start``; by default the home pose, the
  world origin);
- ``STRAIGHT_TRAVERSE`` (G0) and ``STRAIGHT_FEED`` (G1) are straight in world coordinates;
- ``ARC_FEED(first_end, second_end, first_axis, second_axis, rotation, axis_end, a, b, c)`` is
  an arc (a helix with the axis move) in the selected plane: XY (first X, second Y, axis Z),
  XZ (first Z, second X, axis Y) or YZ (first Y, second Z, axis X); rotation > 0 turns from the
  first axis towards the second, |rotation| − 1 extra full turns;
- ``SET_FEED_RATE`` sets the feed of moves with X, Y or Z motion in length units per minute and
  the feed of moves of A and B alone in degrees per minute (LinuxCNC's linear and angular feed:
  the same number, only the first scaled by the units); inverse time (G93) arrives as a feed per
  block; ``USE_TOOL_LENGTH_OFFSET`` gives the tool length (its z), which moves the tip along the
  tool axis; ``SET_MOTION_CONTROL_MODE`` selects exact stops (G61) or blending (G64, its
  tolerance P in length units); ``DWELL`` (G4) stands still for its seconds. Between two moves,
  any call but those of :data:`_NO_STOP` makes LinuxCNC stop (its task waits for motion).

Every other call is listed in :attr:`Program.unmodelled`, never dropped silently.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from powerhead.exceptions import InputError

#: Calls that change nothing the check models (bookkeeping, spindle, coolant, comments...).
_NEUTRAL = frozenset(
    {
        "COMMENT",
        "ON_RESET",
        "PROGRAM_END",
        "PROGRAM_STOP",
        "SET_FEED_REFERENCE",
        "SELECT_TOOL",
        "START_CHANGE",
        "CHANGE_TOOL",
        "CHANGE_TOOL_NUMBER",
        "START_SPINDLE_CLOCKWISE",
        "START_SPINDLE_COUNTERCLOCKWISE",
        "STOP_SPINDLE_TURNING",
        "SET_SPINDLE_SPEED",
        "SET_SPINDLE_MODE",
        "FLOOD_ON",
        "FLOOD_OFF",
        "MIST_ON",
        "MIST_OFF",
        "MESSAGE",
        "DWELL",
        "SET_NAIVECAM_TOLERANCE",
        "ENABLE_FEED_OVERRIDE",
        "ENABLE_SPEED_OVERRIDE",
        "ENABLE_ADAPTIVE_FEED",
        "ENABLE_FEED_HOLD",
        "DISABLE_FEED_OVERRIDE",
        "DISABLE_SPEED_OVERRIDE",
        "DISABLE_ADAPTIVE_FEED",
        "DISABLE_FEED_HOLD",
    }
)
#: Calls that LinuxCNC queues between two moves without stopping (the moves blend under G64);
#: after any other call the machine stops before the next move.
_NO_STOP = frozenset(
    {
        "STRAIGHT_TRAVERSE",
        "STRAIGHT_FEED",
        "ARC_FEED",
        "COMMENT",
        "SET_FEED_RATE",
        "SET_FEED_MODE",
        "SET_FEED_REFERENCE",
        "SET_MOTION_CONTROL_MODE",
        "SET_NAIVECAM_TOLERANCE",
        "SELECT_PLANE",
        "USE_LENGTH_UNITS",
        "SET_G5X_OFFSET",
        "SET_G92_OFFSET",
        "SET_XY_ROTATION",
    }
)
_INCH = 25.4


@dataclass(frozen=True)
class CanonicalCall:
    """One canonical call: its source line (0 for the interpreter's own set-up), name, args."""

    line: int
    name: str
    args: tuple[str, ...]


@dataclass(frozen=True)
class Move:
    """One motion of the program, in world coordinates (mm, deg).

    Attributes:
        line: source line.
        kind: "rapid", "feed" or "arc".
        start, end: (5,) X, Y, Z, A, B.
        feed: programmed linear feed, mm/min (rapids: None, the axes' limits apply).
        tool_length: the active tool-length offset, mm.
        feed_angular: the programmed feed of a move of A and B alone, deg/min.
        exact_stop: the move ends in an exact stop (G61), else LinuxCNC blends it (G64).
        tolerance: the blend tolerance of G64 P, mm (0: none given).
        dwell: seconds the machine stands still before the move (G4).
        stop_before: a call between the previous move and this one makes the machine stop
            (a dwell, a tool change or offset, a spindle or coolant command...): no blend.
        arc: for arcs, (plane axes i, j, k as indices into X Y Z; centre (ci, cj); signed sweep
            in rad; start and end radius), else None.
    """

    line: int
    kind: str
    start: tuple[float, ...]
    end: tuple[float, ...]
    feed: float | None
    tool_length: float
    arc: tuple[int, int, int, float, float, float, float, float] | None = None
    feed_angular: float = 0.0
    exact_stop: bool = True
    tolerance: float = 0.0
    dwell: float = 0.0
    stop_before: bool = False


@dataclass(frozen=True)
class Program:
    """The moves of a program and the calls that were not modelled (name → first line)."""

    moves: tuple[Move, ...]
    unmodelled: dict[str, int] = field(default_factory=dict)
    units: str = "mm"
    start: tuple[float, ...] = (0.0,) * 5

    @cached_property
    def arrays(self) -> dict[str, np.ndarray]:
        """The moves as arrays: start, end (M, 5), rapid (M,), feed, tool, line, and the arcs'
        plane indices (M, 3) and (centre i, centre j, sweep, r0, r1) (M, 5), NaN for lines."""
        moves = self.moves
        arc = np.full((len(moves), 5), np.nan)
        plane = np.zeros((len(moves), 3), dtype=np.intp)
        for k, m in enumerate(moves):
            if m.arc is not None:
                plane[k] = m.arc[:3]
                arc[k] = m.arc[3:]
        return {
            "start": np.array([m.start for m in moves], dtype=float).reshape(-1, 5),
            "end": np.array([m.end for m in moves], dtype=float).reshape(-1, 5),
            "rapid": np.array([m.kind == "rapid" for m in moves], dtype=bool),
            "feed": np.array([m.feed or 0.0 for m in moves], dtype=float),
            "feed_angular": np.array([m.feed_angular for m in moves], dtype=float),
            "exact_stop": np.array([m.exact_stop for m in moves], dtype=bool),
            "tolerance": np.array([m.tolerance for m in moves], dtype=float),
            "dwell": np.array([m.dwell for m in moves], dtype=float),
            "stop_before": np.array([m.stop_before for m in moves], dtype=bool),
            "tool": np.array([m.tool_length for m in moves], dtype=float),
            "line": np.array([m.line for m in moves], dtype=np.int64),
            "plane": plane,
            "arc": arc,
        }


def _floats(call: CanonicalCall, n: int) -> list[float]:
    try:
        values = [float(x) for x in call.args[:n]]
    except ValueError as exc:
        raise InputError(
            f"line {call.line} {call.name}", call.args, "has a non-numeric argument"
        ) from exc
    if len(values) < n:
        raise InputError(f"line {call.line} {call.name}", call.args, f"needs {n} arguments")
    return values


#: Plane → (first, second, axis) indices into X, Y, Z.
_PLANES = {"CANON_PLANE_XY": (0, 1, 2), "CANON_PLANE_XZ": (2, 0, 1), "CANON_PLANE_YZ": (1, 2, 0)}


def program_from_calls(
    calls: list[CanonicalCall], start: tuple[float, ...] | None = None
) -> Program:
    """The moves of a list of canonical calls (see the module docstring), the first from
    ``start`` (X, Y, Z mm, A, B deg; default the world origin)."""
    scale = 1.0  # mm per program unit
    units = "mm"
    g5x = [0.0] * 5  # mm and deg
    g92 = [0.0] * 5
    feed = 0.0  # mm/min
    feed_angular = 0.0  # deg/min
    exact_stop = False  # LinuxCNC starts in G64
    tolerance = 0.0  # mm
    dwell = 0.0  # s, before the next move
    per_rev = False  # G95: the feed is per spindle revolution
    rpm, spindle_on = 0.0, False  # the spindle's commanded speed, rev/min, and whether it turns
    css = False  # G96: the spindle's speed follows the tool's radius

    def feeds(line: int) -> tuple[float, float]:
        """The feeds of a move (mm/min, deg/min): per revolution under G95, times the speed
        that the exported machine's spindle feedback reports (its command)."""
        if not per_rev:
            return feed, feed_angular
        if not spindle_on or rpm == 0.0:
            unmodelled.setdefault(
                "G95 with the spindle stopped (LinuxCNC waits for the spindle forever)", line
            )
            return feed, feed_angular
        if css:
            unmodelled.setdefault("G95 under G96 (the spindle speed follows the radius)", line)
        return feed * rpm, feed_angular * rpm

    stop = False  # a call since the last move stops the machine
    tool = 0.0  # mm
    plane = _PLANES["CANON_PLANE_XY"]
    pos: list[float] = list(start) if start is not None else [0.0] * 5  # world, mm and deg
    moves: list[Move] = []
    unmodelled: dict[str, int] = {}

    def world(prog: list[float]) -> list[float]:
        lin = [scale * prog[k] + g5x[k] + g92[k] for k in range(3)]
        ang = [prog[k] + g5x[k] + g92[k] for k in (3, 4)]
        return lin + ang

    for call in calls:
        name = call.name
        if name == "USE_LENGTH_UNITS":
            inch = call.args and "INCH" in call.args[0]
            scale, units = (_INCH, "inch") if inch else (1.0, "mm")
        elif name in ("SET_G5X_OFFSET", "SET_G92_OFFSET"):
            values = _floats(call, 7 if name == "SET_G5X_OFFSET" else 6)
            off = values[1:6] if name == "SET_G5X_OFFSET" else values[:5]
            off = [scale * off[k] for k in range(3)] + off[3:5]
            (g5x if name == "SET_G5X_OFFSET" else g92)[:] = off
        elif name == "SET_FEED_RATE":
            rate = _floats(call, 1)[0]
            feed, feed_angular = rate * scale, rate
        elif name == "SET_MOTION_CONTROL_MODE":
            exact_stop = bool(call.args) and "EXACT" in call.args[0]
            given = CanonicalCall(call.line, call.name, call.args[1:2])
            tolerance = scale * _floats(given, 1)[0] if len(call.args) > 1 else 0.0
        elif name == "DWELL":
            dwell += _floats(call, 1)[0]
            stop = True
        elif name == "USE_TOOL_LENGTH_OFFSET":
            tool = _floats(call, 3)[2] * scale
        elif name == "SELECT_PLANE":
            if not call.args or call.args[0] not in _PLANES:
                unmodelled.setdefault(f"SELECT_PLANE({', '.join(call.args)})", call.line)
            else:
                plane = _PLANES[call.args[0]]
        elif name in ("STRAIGHT_TRAVERSE", "STRAIGHT_FEED"):
            values = _floats(call, 6)
            end = world(values[:5])
            begin = pos
            if values[5] != 0.0:
                unmodelled.setdefault("C axis (the head has no spin axis)", call.line)
            kind = "rapid" if name == "STRAIGHT_TRAVERSE" else "feed"
            f_lin, f_ang = feeds(call.line) if kind == "feed" else (feed, feed_angular)
            moves.append(
                Move(
                    call.line,
                    kind,
                    tuple(begin),
                    tuple(end),
                    None if kind == "rapid" else f_lin,
                    tool,
                    feed_angular=f_ang,
                    exact_stop=exact_stop,
                    tolerance=tolerance,
                    dwell=dwell,
                    stop_before=stop,
                )
            )
            pos, dwell, stop = end, 0.0, False
        elif name == "ARC_FEED":
            v = _floats(call, 9)
            i, j, k = plane
            prog_end = [0.0] * 5
            prog_end[i], prog_end[j], prog_end[k] = v[0], v[1], v[5]
            prog_end[3], prog_end[4] = v[6], v[7]
            end = world(prog_end)
            begin = pos
            off = [g5x[m] + g92[m] for m in range(3)]
            ci, cj = scale * v[2] + off[i], scale * v[3] + off[j]
            a0 = math.atan2(begin[j] - cj, begin[i] - ci)
            a1 = math.atan2(end[j] - cj, end[i] - ci)
            turns = int(v[4])
            if turns == 0:
                raise InputError(f"line {call.line} ARC_FEED", call.args, "rotation must not be 0")
            if turns > 0:
                sweep = (a1 - a0) % (2 * math.pi) or 2 * math.pi
                sweep += 2 * math.pi * (turns - 1)
            else:
                sweep = -((a0 - a1) % (2 * math.pi) or 2 * math.pi)
                sweep -= 2 * math.pi * (-turns - 1)
            r0 = math.hypot(begin[i] - ci, begin[j] - cj)
            r1 = math.hypot(end[i] - ci, end[j] - cj)
            f_lin, f_ang = feeds(call.line)
            moves.append(
                Move(
                    call.line,
                    "arc",
                    tuple(begin),
                    tuple(end),
                    f_lin,
                    tool,
                    (i, j, k, ci, cj, sweep, r0, r1),
                    f_ang,
                    exact_stop,
                    tolerance,
                    dwell,
                    stop,
                )
            )
            pos, dwell, stop = end, 0.0, False
        elif name == "SET_XY_ROTATION":
            if _floats(call, 1)[0] != 0.0:
                unmodelled.setdefault("SET_XY_ROTATION (G10 L2 R)", call.line)
        elif name == "SET_FEED_MODE":
            mode = call.args[1].strip() if len(call.args) > 1 else "0"
            if mode not in ("0", "1"):
                unmodelled.setdefault(f"SET_FEED_MODE({', '.join(call.args)})", call.line)
            per_rev = mode == "1"
        elif name == "SET_SPINDLE_SPEED":
            rpm = abs(_floats(call, 2)[1])
        elif name in ("START_SPINDLE_CLOCKWISE", "START_SPINDLE_COUNTERCLOCKWISE"):
            spindle_on = True
        elif name == "STOP_SPINDLE_TURNING":
            spindle_on = False
        elif name == "SET_SPINDLE_MODE":
            given = CanonicalCall(call.line, call.name, tuple(" ".join(call.args).split())[1:2])
            css = bool(given.args) and _floats(given, 1)[0] != 0.0
        elif name not in _NEUTRAL:
            unmodelled.setdefault(name, call.line)
        if name not in _NO_STOP:
            stop = True
    program = Program(tuple(moves), unmodelled, units, tuple(start or (0.0,) * 5))
    _ = program.arrays  # built once, with the moves: the check's hot path reads arrays only
    return program
