"""Canonical machining calls (LinuxCNC's canonical interface) → the moves of a program.

An interpreter adapter (``powerhead.app.external.rs274``) yields :class:`CanonicalCall` values; this module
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

import itertools
import math
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from powerhead.exceptions import InputError
from powerhead.types import FloatArray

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


def split_args(text: str) -> tuple[str, ...]:
    """The arguments of a call's text (between its parentheses): comma-separated, and
    ``USE_TOOL_LENGTH_OFFSET`` separates its x y z by spaces too."""
    return tuple(text.replace(",", " ").split())


@dataclass(frozen=True)
class CanonicalCalls:
    """The canonical calls of a program as columns, as an adapter yields them: per call its
    source line (0 for the interpreter's set-up), its name and the text of its arguments.
    Iterating gives :class:`CanonicalCall` values.

    ``numbers`` (N, W) and ``counts`` (N,) are what an adapter has already parsed of the
    texts, or None: call r's text is ``counts[r]`` comma-separated numbers, ``numbers[r,
    :counts[r]]``; a count of −1 is a text not parsed (:func:`program_from_calls` reads it).
    """

    lines: tuple[int, ...]
    names: tuple[str, ...]
    texts: tuple[str, ...]
    numbers: FloatArray | None = field(default=None, compare=False, repr=False)
    counts: np.ndarray | None = field(default=None, compare=False, repr=False)

    def __len__(self) -> int:
        return len(self.names)

    def __iter__(self) -> Iterator[CanonicalCall]:
        for line, name, text in zip(self.lines, self.names, self.texts, strict=True):
            yield CanonicalCall(line, name, split_args(text))

    @classmethod
    def of(cls, calls: Iterable[CanonicalCall]) -> CanonicalCalls:
        """The columns of a sequence of calls."""
        listed = list(calls)
        return cls(
            tuple(c.line for c in listed),
            tuple(c.name for c in listed),
            tuple(", ".join(c.args) for c in listed),
        )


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


#: The keys of :attr:`Program.arrays`.
ARRAY_KEYS = (
    "start", "end", "rapid", "feed", "feed_angular", "exact_stop", "tolerance", "dwell",
    "stop_before", "tool", "line", "plane", "arc",
)  # fmt: skip


@dataclass(frozen=True)
class Program:
    """The moves of a program as arrays (see :attr:`arrays`), the calls that were not modelled
    (name → first line), the length units in force at its end and where its first move starts.

    ``arrays`` holds, for M moves: start, end (M, 5) X Y Z mm, A B deg; rapid (M,) bool; feed
    (mm/min, 0 for rapids) and feed_angular (deg/min); exact_stop, stop_before (bool);
    tolerance (mm), dwell (s), tool (mm); line (int); the arcs' plane indices (M, 3) and
    (centre i, centre j, sweep rad, r0, r1) (M, 5), NaN for straight moves (see :class:`Move`).
    """

    arrays: dict[str, np.ndarray]
    unmodelled: dict[str, int] = field(default_factory=dict)
    units: str = "mm"
    start: tuple[float, ...] = (0.0,) * 5

    @property
    def count(self) -> int:
        """The number of moves."""
        return int(self.arrays["line"].size)

    @cached_property
    def moves(self) -> tuple[Move, ...]:
        """The moves as :class:`Move` values."""
        a = self.arrays
        out = []
        for k in range(self.count):
            is_arc = not math.isnan(a["arc"][k, 2])
            rapid = bool(a["rapid"][k])
            arc = (*map(int, a["plane"][k]), *map(float, a["arc"][k])) if is_arc else None
            out.append(
                Move(
                    int(a["line"][k]),
                    "rapid" if rapid else "arc" if is_arc else "feed",
                    tuple(map(float, a["start"][k])),
                    tuple(map(float, a["end"][k])),
                    None if rapid else float(a["feed"][k]),
                    float(a["tool"][k]),
                    arc,  # type: ignore[arg-type]
                    float(a["feed_angular"][k]),
                    bool(a["exact_stop"][k]),
                    float(a["tolerance"][k]),
                    float(a["dwell"][k]),
                    bool(a["stop_before"][k]),
                )
            )
        return tuple(out)

    @classmethod
    def of_moves(
        cls,
        moves: Sequence[Move],
        unmodelled: dict[str, int] | None = None,
        units: str = "mm",
        start: tuple[float, ...] = (0.0,) * 5,
    ) -> Program:
        """The program of a sequence of :class:`Move` values."""
        arc = np.full((len(moves), 5), np.nan)
        plane = np.zeros((len(moves), 3), dtype=np.intp)
        for k, m in enumerate(moves):
            if m.arc is not None:
                plane[k] = m.arc[:3]
                arc[k] = m.arc[3:]
        arrays = {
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
        return cls(arrays, dict(unmodelled or {}), units, tuple(start))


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


def _numbers(
    lines: Sequence[int], names: Sequence[str], texts: Sequence[str], n: int
) -> FloatArray:
    """(K, n) the first ``n`` numbers of each of K calls' argument texts, parsed at once;
    InputError naming the first call whose arguments are not n numbers."""
    if not texts:
        return np.zeros((0, n))
    widths = [t.count(",") for t in texts]
    width = widths[0] + 1
    if width >= n and widths.count(width - 1) == len(widths):
        try:
            values = np.array(",".join(texts).split(","), dtype=float).reshape(-1, width)
            return values[:, :n]
        except ValueError:
            pass
    for line, name, text in zip(lines, names, texts, strict=True):
        _floats(CanonicalCall(line, name, split_args(text)), n)  # raises for the bad one
    raise InputError(f"line {lines[0]} {names[0]}", texts[0], f"needs {n} numbers")  # unreachable


#: Plane → (first, second, axis) indices into X, Y, Z.
_PLANES = {"CANON_PLANE_XY": (0, 1, 2), "CANON_PLANE_XZ": (2, 0, 1), "CANON_PLANE_YZ": (1, 2, 0)}
#: Motion calls → kind codes in :func:`program_from_calls`.
_RAPID, _FEED, _ARC = 0, 1, 2
_MOTION = {"STRAIGHT_TRAVERSE": _RAPID, "STRAIGHT_FEED": _FEED, "ARC_FEED": _ARC}
#: The columns of a motion state in :func:`program_from_calls`.
_SCALE, _OFF, _F, _FA, _EXACT, _TOL, _TOOL, _PLANE, _PER_REV, _SPINDLE, _RPM, _CSS = (
    0, 1, 6, 7, 8, 9, 10, 11, 14, 15, 16, 17,
)  # fmt: skip


def program_from_calls(
    calls: CanonicalCalls | Iterable[CanonicalCall], start: tuple[float, ...] | None = None
) -> Program:
    """The moves of canonical calls (see the module docstring), the first from ``start`` (X, Y,
    Z mm, A, B deg; default the world origin).

    The calls other than motion are read once, in order, for the state they set (units,
    offsets, feeds, modes, the tool, the plane); each move runs in the state that the calls
    before it left, and the moves' numbers are parsed and turned into world coordinates for
    all moves at once.
    """
    columns = calls if isinstance(calls, CanonicalCalls) else CanonicalCalls.of(calls)
    names = columns.names
    n = len(names)
    kinds = np.fromiter(map(_MOTION.get, names, itertools.repeat(-1)), dtype=np.int64, count=n)
    others = np.flatnonzero(kinds < 0)
    motions = np.flatnonzero(kinds >= 0)
    # an other call right after a move starts a new gap (no dwell, no stop yet); one right
    # before a move hands it the state, the dwell and the stop
    after_move = (others == 0) | (kinds[others - 1] >= 0)
    before_move = np.zeros(others.size, dtype=bool)
    inner = others + 1 < n
    before_move[inner] = kinds[others[inner] + 1] >= 0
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
    stop = False  # a call since the last move stops the machine
    tool = 0.0  # mm
    plane = _PLANES["CANON_PLANE_XY"]
    unmodelled: dict[str, int] = {}
    # per move that follows an other call (and a first call that moves): its state, dwell, stop
    states: list[tuple[float, ...]] = []
    gaps: list[tuple[float, bool]] = []

    def state() -> tuple[float, ...]:
        off = [g5x[k] + g92[k] for k in range(5)]
        return (scale, *off, feed, feed_angular, exact_stop, tolerance, tool, *plane,
                per_rev, spindle_on, rpm, css)  # fmt: skip

    if n and kinds[0] >= 0:
        states.append(state())
        gaps.append((0.0, False))
    lines, texts = columns.lines, columns.texts
    for i, fresh, handing in zip(
        others.tolist(), after_move.tolist(), before_move.tolist(), strict=True
    ):
        if fresh:
            dwell, stop = 0.0, False
        name = names[i]
        call = CanonicalCall(lines[i], name, split_args(texts[i]))
        if name == "USE_LENGTH_UNITS":
            inch = call.args and "INCH" in call.args[0]
            scale, units = (_INCH, "inch") if inch else (1.0, "mm")
        elif name in ("SET_G5X_OFFSET", "SET_G92_OFFSET"):
            values = _floats(call, 7 if name == "SET_G5X_OFFSET" else 6)
            offset = values[1:6] if name == "SET_G5X_OFFSET" else values[:5]
            offset = [scale * offset[k] for k in range(3)] + offset[3:5]
            (g5x if name == "SET_G5X_OFFSET" else g92)[:] = offset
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
        if handing:
            states.append(state())
            gaps.append((dwell, stop))
    begin = tuple(start) if start is not None else (0.0,) * 5
    arrays = _move_arrays(columns, motions, kinds[motions], states, gaps, begin, unmodelled)
    ordered = dict(sorted(unmodelled.items(), key=lambda kv: kv[1]))
    return Program(arrays, ordered, units, tuple(float(v) for v in begin))


def _move_arrays(
    columns: CanonicalCalls,
    motions: np.ndarray,
    kind: np.ndarray,
    states: list[tuple[float, ...]],
    gaps: list[tuple[float, bool]],
    begin: tuple[float, ...],
    unmodelled: dict[str, int],
) -> dict[str, np.ndarray]:
    """:attr:`Program.arrays` of the moves, the calls ``motions`` of ``columns`` (of kinds
    ``kind``): a move that follows another runs in its state, and one that follows other calls
    in the next of ``states``, with the next of ``gaps`` (the dwell before it, s, and whether
    the machine stops); notes on unmodelled motion go into ``unmodelled``."""
    m = motions.size
    fresh = np.ones(m, dtype=bool)
    fresh[1:] = motions[1:] != motions[:-1] + 1
    sids = np.cumsum(fresh) - 1
    line = np.fromiter(map(columns.lines.__getitem__, motions.tolist()), np.int64, count=m)
    st = np.array(states, dtype=float).reshape(-1, 18)[sids] if m else np.zeros((0, 18))
    dwells = np.zeros(m)
    stops = np.zeros(m, dtype=bool)
    if m:
        dwells[fresh], stops[fresh] = np.array(gaps, dtype=float).reshape(-1, 2).T
    names = columns.names
    texts = columns.texts
    prog = np.zeros((m, 5))
    c_axis = np.zeros(m)
    arc = np.full((m, 5), np.nan)
    plane = st[:, _PLANE : _PLANE + 3].astype(np.intp)
    straight = np.flatnonzero(kind != _ARC)
    arcs = np.flatnonzero(kind == _ARC)

    def pick(rows: np.ndarray, n: int) -> FloatArray:
        calls = motions[rows]
        if columns.numbers is not None and columns.counts is not None and calls.size:
            counts = columns.counts[calls]
            if counts[0] >= n and np.all(counts == counts[0]):
                return columns.numbers[calls, :n]
        listed = calls.tolist()
        return _numbers(
            [columns.lines[r] for r in listed],
            ["ARC_FEED" if names[r] == "ARC_FEED" else "STRAIGHT_FEED" for r in listed],
            [texts[r] for r in listed],
            n,
        )

    v = pick(straight, 6)
    prog[straight], c_axis[straight] = v[:, :5], v[:, 5]
    w = pick(arcs, 9)
    rows = np.arange(arcs.size)
    pa = plane[arcs]
    for col, src in ((0, 0), (1, 1), (2, 5)):
        prog[arcs, pa[:, col]] = w[rows, src]
    prog[arcs, 3:5], c_axis[arcs] = w[:, 6:8], w[:, 8]
    scale = st[:, _SCALE]
    off = st[:, _OFF : _OFF + 5]
    end = prog + off
    end[:, :3] = scale[:, None] * prog[:, :3] + off[:, :3]
    start = np.vstack([np.array([begin], dtype=float), end[:-1]]) if m else np.zeros((0, 5))
    if np.any(c_axis != 0.0):
        unmodelled.setdefault(
            "C axis (the head has no spin axis)", int(line[np.argmax(c_axis != 0.0)])
        )
    if arcs.size:
        i, j = pa[:, 0], pa[:, 1]
        sa, ea = start[arcs], end[arcs]
        ci = scale[arcs] * w[:, 2] + off[arcs, i]
        cj = scale[arcs] * w[:, 3] + off[arcs, j]
        a0 = np.arctan2(sa[rows, j] - cj, sa[rows, i] - ci)
        a1 = np.arctan2(ea[rows, j] - cj, ea[rows, i] - ci)
        turns = np.trunc(w[:, 4])
        if np.any(turns == 0):
            bad = int(np.argmax(turns == 0))
            raise InputError(
                f"line {line[arcs[bad]]} ARC_FEED",
                split_args(texts[motions[arcs[bad]]]),
                "rotation must not be 0",
            )
        two_pi = 2 * math.pi
        ccw = np.mod(a1 - a0, two_pi)
        cw = np.mod(a0 - a1, two_pi)
        sweep = np.where(
            turns > 0,
            np.where(ccw == 0, two_pi, ccw) + two_pi * (turns - 1),
            -np.where(cw == 0, two_pi, cw) - two_pi * (-turns - 1),
        )
        r0 = np.hypot(sa[rows, i] - ci, sa[rows, j] - cj)
        r1 = np.hypot(ea[rows, i] - ci, ea[rows, j] - cj)
        arc[arcs] = np.column_stack([ci, cj, sweep, r0, r1])
    rapid = kind == _RAPID
    feed, feed_angular = st[:, _F].copy(), st[:, _FA].copy()
    per_rev = (st[:, _PER_REV] != 0) & ~rapid
    stopped = per_rev & ((st[:, _SPINDLE] == 0) | (st[:, _RPM] == 0))
    if stopped.any():
        unmodelled.setdefault(
            "G95 with the spindle stopped (LinuxCNC waits for the spindle forever)",
            int(line[np.argmax(stopped)]),
        )
    turning = per_rev & ~stopped
    if np.any(turning & (st[:, _CSS] != 0)):
        unmodelled.setdefault(
            "G95 under G96 (the spindle speed follows the radius)",
            int(line[np.argmax(turning & (st[:, _CSS] != 0))]),
        )
    feed[turning] *= st[turning, _RPM]
    feed_angular[turning] *= st[turning, _RPM]
    feed[rapid] = 0.0
    return {
        "start": start,
        "end": end,
        "rapid": rapid,
        "feed": feed,
        "feed_angular": feed_angular,
        "exact_stop": st[:, _EXACT] != 0,
        "tolerance": st[:, _TOL].copy(),
        "dwell": dwells,
        "stop_before": stops,
        "tool": st[:, _TOOL].copy(),
        "line": line,
        "plane": np.where(kind[:, None] == _ARC, plane, 0).astype(np.intp),
        "arc": arc,
    }
