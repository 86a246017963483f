"""How LinuxCNC 2.9's trajectory planner joins consecutive moves: exact stops, blend arcs,
tangent joins and parabolic blends, and when the machine is where along the blended path.

The rules are those of ``tp.c``, ``tc.c`` and ``blendmath.c`` of LinuxCNC 2.9 (default
``[TRAJ]`` settings: arc blends on, kink ratio 0.1, no feed override above 100 %), for the
moves of a program in order. Between a move and the next one that moves:

- **Stop** where the first ends in an exact stop (G61), where a call between them makes the
  machine wait (a dwell, a tool change...; :data:`~.canonical._NO_STOP`), between a rapid and
  a feed move, or at a reversal of XYZ moves (the directions within 2° of opposite). A G64
  move that no next move reaches before it ends (a call between, or the program's end) keeps
  its parabolic ending: it runs at half its acceleration.
- **Parabolic blend** where either move turns A or B: the first move runs at half its
  acceleration (the second too where it ends in a parabolic blend of its own; LinuxCNC 2.9
  marks the second as blending only when it chose the blend over a blend arc); the second
  starts when the first, on its final deceleration, falls below its
  blend speed (``tpComputeBlendVelocity``: the longer of the two ramp times, at most each
  move's length over its speed, and under G64 P at most 2·√(a·P / cos θ)), and accelerates at
  its own rate while the first ramps down. The machine is at the sum of both moves' displacements meanwhile.
- **Tangent join** where the directions differ so little that the change of direction needs
  under 10 % of the axes' acceleration (``tpSetupTangent``): the path runs on at the slower
  move's speed, each move's acceleration reduced by that share.
- **Blend arc** between two straight XYZ moves otherwise (``blendComputeParameters``): a
  circular arc tangent to both, its radius limited by the tolerance (G64 P, else a quarter of
  the shorter move), by half of each move, and its speed by the acceleration normal to it
  (√(1 − 0.5²) of the plane's acceleration); the arc gets half the plane's acceleration along
  it. Where an arc (G2/G3) meets a move at a corner, LinuxCNC 2.9 builds a blend arc of another
  kind which is not modelled: such corners are taken as the better of the parabolic blend and
  the tangent join, as LinuxCNC does when its blend arc cannot be made.

Joined moves form chains; along a chain the speed at each join is at most both sides' speeds
and what the planner's look-ahead allows (forward and backward passes with each element's
acceleration, as ``tpRunOptimization``), and each element runs a trapezoid between its end
speeds. Each element is capped at its length per 1.02 servo periods (``TP_MIN_SEGMENT_CYCLES``).
Not modelled: the look-ahead's depth of 50 segments, feed override, and the blend arcs'
"consume" of very short moves.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from powerhead.kernels import kernel, run_small
from powerhead.types import FloatArray

#: The planner's servo period, s (the exported machine's).
CYCLE_TIME = 1e-3
#: Join kinds at the end of an element.
STOP, PARABOLIC, TANGENT, ARC = 0, 1, 2, 3
_KINK_RATIO = 0.1
_ACC_TAN = 0.5
_ACC_NORMAL = math.sqrt(1.0 - _ACC_TAN**2)
_SHARP = (math.pi * 2.0 / 180.0) ** 2
_MIN_CYCLES = 1.02


@dataclass(frozen=True)
class Elements:
    """The path as the planner runs it: E elements in order, each a piece of a move or a blend
    arc, with its time law.

    Attributes:
        move: (E,) the move it belongs to (a blend arc: the move before it, whose line LinuxCNC
            reports while on it).
        arc: (E,) True for a blend arc.
        s0: (E,) where a piece starts along its move (mm, or deg for a rotary-only move).
        length: (E,) its length (same unit).
        centre, e1, e2: (E, 3) a blend arc's centre and unit vectors (mm): the point at arc
            length s is centre + R·(cos(s/R)·e1 + sin(s/R)·e2).
        radius: (E,) a blend arc's radius R, mm.
        t0: (E,) when it starts, s.
        ramp: (E,) the time of its start ramp (parabolic blend), s; slope: its acceleration then.
        vs, vp, vf, accel: (E,) its speed after the ramp, its peak and its final speed (per s),
            and its acceleration (per s²).
        overlap_next: (E,) True where the next element starts before this one ends.
        duration: (E,) s.
    """

    move: np.ndarray
    arc: np.ndarray
    s0: FloatArray
    length: FloatArray
    centre: FloatArray
    e1: FloatArray
    e2: FloatArray
    radius: FloatArray
    t0: FloatArray
    ramp: FloatArray
    slope: FloatArray
    vs: FloatArray
    vp: FloatArray
    vf: FloatArray
    accel: FloatArray
    overlap_next: np.ndarray
    duration: FloatArray

    def _phases(self, e: np.ndarray) -> tuple[FloatArray, ...]:
        a, vs, vp, vf = self.accel[e], self.vs[e], self.vp[e], self.vf[e]
        tr, k = self.ramp[e], self.slope[e]
        d0 = 0.5 * k * tr * tr
        d_acc = (vp * vp - vs * vs) / (2.0 * a)
        d_dec = (vp * vp - vf * vf) / (2.0 * a)
        d_cru = np.maximum(self.length[e] - d0 - d_acc - d_dec, 0.0)
        return a, vs, vp, tr, k, d0, d_acc, d_cru

    def time_at(self, e: np.ndarray, s: FloatArray) -> FloatArray:
        """Seconds after element ``e``'s start when it has run ``s`` along it (K,)."""
        a, vs, vp, tr, k, d0, d_acc, d_cru = self._phases(e)
        t_acc, t_cru = (vp - vs) / a, d_cru / np.maximum(vp, 1e-300)
        with np.errstate(invalid="ignore", divide="ignore"):
            in_ramp = np.sqrt(2.0 * s / np.maximum(k, 1e-300))
            r = s - d0
            up = (np.sqrt(np.maximum(vs * vs + 2.0 * a * r, 0.0)) - vs) / a
            cruise = t_acc + (r - d_acc) / vp
            left = r - d_acc - d_cru
            down = t_acc + t_cru + (vp - np.sqrt(np.maximum(vp * vp - 2.0 * a * left, 0.0))) / a
            t = np.where(
                s <= d0, in_ramp, tr + np.where(r <= d_acc, up, np.where(left <= 0, cruise, down))
            )
        return np.where(self.length[e] > 0.0, np.minimum(t, self.duration[e]), 0.0)

    def distance_at(self, e: np.ndarray, t: FloatArray) -> FloatArray:
        """How far along element ``e`` the machine is ``t`` seconds after its start (K,)."""
        a, vs, vp, tr, k, d0, d_acc, d_cru = self._phases(e)
        t = np.clip(t, 0.0, self.duration[e])
        t_acc, t_cru = (vp - vs) / a, d_cru / np.maximum(vp, 1e-300)
        u = t - tr
        ramp = 0.5 * k * t * t
        up = d0 + vs * u + 0.5 * a * u * u
        w = u - t_acc
        cruise = d0 + d_acc + vp * w
        x = w - t_cru
        down = d0 + d_acc + d_cru + vp * x - 0.5 * a * x * x
        s = np.where(t <= tr, ramp, np.where(u <= t_acc, up, np.where(w <= t_cru, cruise, down)))
        return np.clip(s, 0.0, self.length[e])


#: Up to this many moves the planner runs as plain Python, about 0.2 ms a move, against
#: numba's start-up of about 1.5 s in each process.
PYTHON_MOVES = 2048


@kernel(cache=True, error_model="numpy")
def _inscribed(n, bound):  # type: ignore[no-untyped-def]
    """``calculateInscribedDiameter``: the smallest axis bound projected into the plane of
    unit normal ``n``."""
    out = np.inf
    for k in range(3):
        s = math.sqrt(max(1.0 - n[k] * n[k], 1e-24))
        out = min(out, bound[k] / s)
    return out


@kernel(cache=True, error_model="numpy")
def _join(  # type: ignore[no-untyped-def]
    i, j, trimmed_i, L, nominal, tgt, vlim, acc, u0, u1, rotary, circular, tol, acc_b, vel_b
):
    """The join of move i (its remaining length ``trimmed_i``) with move j: (kind, kink
    speed, kink acceleration share, blend radius, trim, arc speed, arc acceleration)."""
    a1, a2 = u1[i], u0[j]
    if rotary[i] or rotary[j]:
        return PARABOLIC, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    s = a1 + a2
    if s[0] * s[0] + s[1] * s[1] + s[2] * s[2] < _SHARP:
        return STOP, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    v_max = min(tgt[i], tgt[j])
    a_inst = v_max / CYCLE_TIME + acc[j]
    scale = 0.0
    for k in range(3):
        scale = max(scale, abs(a_inst * (a2[k] - a1[k])) / acc_b[k])
    if circular[i] or circular[j]:
        scale /= _ACC_TAN
    if scale < _KINK_RATIO:
        return TANGENT, v_max, scale, 0.0, 0.0, 0.0, 0.0
    kink = v_max * _KINK_RATIO / scale
    dot = min(max(a1[0] * a2[0] + a1[1] * a2[1] + a1[2] * a2[2], -1.0), 1.0)
    theta = math.acos(-dot) / 2.0
    if not circular[i] and not circular[j] and theta > 1e-6 and math.pi / 2 - theta > 1e-6:
        phi = math.pi - 2.0 * theta
        t1 = tol[i] if tol[i] > 0 else 0.25 * nominal[i]
        t2 = tol[j] if tol[j] > 0 else 0.25 * nominal[j]
        tolerance = min(min(t1, t2), 0.25 * min(nominal[i], nominal[j]))
        b = np.empty(3)
        b[0] = a1[1] * a2[2] - a1[2] * a2[1]
        b[1] = a1[2] * a2[0] - a1[0] * a2[2]
        b[2] = a1[0] * a2[1] - a1[1] * a2[0]
        b = b / np.sqrt(np.sum(b * b))
        a_max = _inscribed(b, acc_b)
        a_n = a_max * _ACC_NORMAL
        v_req = max(tgt[i], tgt[j])
        phi_eff = min(phi, math.pi * 0.49)
        v1 = min(vlim[i], vlim[j] / math.cos(phi_eff))
        v2 = min(vlim[j], vlim[i] / math.cos(phi_eff))
        base = np.sqrt(np.sum((a2 * v2 - a1 * v1) ** 2))
        v_alt = v1 * v2 * math.sin(phi) / base
        v_goal = min(v_req, max(v_alt, _inscribed(b, vel_b)))
        l1 = min(trimmed_i, 0.5 * nominal[i])
        l2 = 0.5 * L[j]
        d_tol = math.cos(theta) * tolerance / (1.0 - math.sin(theta))
        d_geom = min(min(l1, l2), d_tol)
        r_geom = math.tan(theta) * d_geom
        v_plan = min(math.sqrt(a_n * r_geom), v_goal)
        a_par = 0.5 * a_max
        t_blend = min(math.sqrt(2.0 * a_par * d_geom), v_plan) / a_par
        r_blend = min(t_blend * v_plan / phi, r_geom)
        r_plan = max(v_plan * v_plan / a_n, r_blend)
        if r_plan >= 1e-12 and r_plan * phi >= 1e-6 and v_plan >= kink:
            return ARC, 0.0, 0.0, r_plan, r_plan / math.tan(theta), min(v_plan, v_req), a_max
    return PARABOLIC, kink, _KINK_RATIO, 0.0, 0.0, 0.0, 0.0


@kernel(cache=True, error_model="numpy")
def _peak(a, length, vs, vf, vmax):  # type: ignore[no-untyped-def]
    return min(vmax, math.sqrt(max(a * length + 0.5 * (vs * vs + vf * vf), 0.0)))


@kernel(cache=True, error_model="numpy")
def _plan(  # type: ignore[no-untyped-def]
    L,
    tgt,
    vlim,
    acc,
    u0,
    u1,
    corner,
    rotary,
    circular,
    rapid,
    blends,
    joined,
    tol,
    dwell,
    acc_b,
    vel_b,
    out_i,
    out_f,
):
    """Fill the elements (see :class:`Elements`) of M moves that move; returns their number.
    ``out_i`` (2M, 3): move, arc, join kind at its end; ``out_f`` (2M, 24): s0, length, target
    speed, acceleration, kink share, centre, e1, e2, radius, t0, ramp, slope, vs, vp, vf,
    duration, tolerance."""
    m = L.shape[0]
    n = 0
    trim_start = 0.0
    share_prev = 0.0
    half = np.zeros(m, dtype=np.bool_)
    for i in range(m):
        # A move to be blended keeps its parabolic end (half its acceleration) when no next
        # move reaches the planner before it ends (a call in between, or the program's end).
        if blends[i] and not (joined[i] and i + 1 < m):
            half[i] = True
        if i + 1 < m and joined[i] and (rotary[i] or rotary[i + 1]) and rapid[i] == rapid[i + 1]:
            half[i] = True
    for i in range(m):
        kind, kink, share, r, d, v_arc, a_arc = STOP, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
        # Between a rapid and a feed move the planner stops (handleModeChange).
        if i + 1 < m and joined[i] and rapid[i] == rapid[i + 1]:
            kind, kink, share, r, d, v_arc, a_arc = _join(
                i, i + 1, L[i] - trim_start, L, L, tgt, vlim, acc, u0, u1, rotary, circular,
                tol, acc_b, vel_b,
            )  # fmt: skip
            if kind == PARABOLIC and kink > 0.0:
                # No blend arc: the better of a parabolic blend and the tangent join.
                a_p, a_q = 0.5 * acc[i], 0.5 * acc[i + 1]
                vb = min(math.sqrt(a_p * L[i]), tgt[i])
                vq = min(math.sqrt(a_q * L[i + 1]), tgt[i + 1])
                t_b = min(min(L[i] / vb, L[i + 1] / vq), max(vb / a_p, vq / a_q))
                dot = min(max(np.sum(u1[i] * u0[i + 1]), -1.0), 1.0)
                net = math.sin(math.acos(-dot) / 2.0) * (min(vb, t_b * a_p) + min(vq, t_b * a_q))
                if kink > 0.25 * net:
                    kind = TANGENT
                else:
                    half[i] = True
                    half[i + 1] = True
        a_i = acc[i] * (0.5 if half[i] else 1.0) * (1.0 - max(share, share_prev))
        out_i[n, 0], out_i[n, 1], out_i[n, 2] = i, 0, kind
        out_f[n, 0] = trim_start
        out_f[n, 1] = L[i] - trim_start - d
        out_f[n, 2] = tgt[i]
        out_f[n, 3] = a_i
        out_f[n, 4] = kink if kind == TANGENT else np.inf
        out_f[n, 23] = tol[i]
        n += 1
        share_prev = share if kind == TANGENT else 0.0
        trim_start = 0.0
        if kind == ARC:
            a1, a2 = u1[i], u0[i + 1]
            p1 = corner[i] - a1 * d
            normal = a2 - a1
            normal = normal / np.sqrt(np.sum(normal * normal))
            theta = math.acos(min(max(-np.sum(a1 * a2), -1.0), 1.0)) / 2.0
            centre = corner[i] + normal * (r / math.sin(theta))
            out_i[n, 0], out_i[n, 1], out_i[n, 2] = i, 1, TANGENT
            out_f[n, 0] = 0.0
            out_f[n, 1] = r * (math.pi - 2.0 * theta)
            out_f[n, 2] = v_arc
            out_f[n, 3] = a_arc * _ACC_TAN
            out_f[n, 4] = np.inf
            out_f[n, 5:8] = centre
            out_f[n, 8:11] = (p1 - centre) / r
            out_f[n, 11:14] = a1
            out_f[n, 14] = r
            out_f[n, 23] = tol[i]
            n += 1
            trim_start = d
    # Speeds: element k's target, capped by its length per 1.02 periods.
    # A piece that blend arcs consumed whole has no length: the path runs through it.
    for k in range(n):
        if out_f[k, 1] <= 1e-12:
            out_f[k, 1] = 0.0
            out_f[k, 2] = np.inf
        else:
            out_f[k, 2] = min(out_f[k, 2], out_f[k, 1] / (CYCLE_TIME * _MIN_CYCLES))
    # Chains, in order: backward pass (final speeds), then the start ramp and forward pass.
    t_next, ramp_next, slope_next = 0.0, 0.0, 0.0
    first = 0
    while first < n:
        last = first
        while (out_i[last, 2] == TANGENT or out_i[last, 2] == ARC) and last + 1 < n:
            last += 1
        vf = np.zeros(last - first + 1)
        for k in range(last - 1, first - 1, -1):
            q = k + 1
            cap = min(min(out_f[k, 2], out_f[q, 2]), out_f[k, 4])
            vf[k - first] = min(
                cap, math.sqrt(vf[q - first] ** 2 + 2.0 * out_f[q, 3] * out_f[q, 1])
            )
        move0 = out_i[first, 0]
        t = t_next + (dwell[move0] if out_i[first, 1] == 0 and out_f[first, 0] == 0.0 else 0.0)
        tr, slope = ramp_next, slope_next
        d0 = 0.5 * slope * tr * tr
        v = slope * tr
        for k in range(first, last + 1):
            a, length = out_f[k, 3], out_f[k, 1]
            lr = length - (d0 if k == first else 0.0)
            end = min(vf[k - first], math.sqrt(v * v + 2.0 * a * max(lr, 0.0)))
            vf[k - first] = end
            if length <= 0.0:
                vp, dur = end, 0.0
            else:
                vp = max(_peak(a, lr, v, end, out_f[k, 2]), max(v, end))
                dur = (tr if k == first else 0.0) + (vp - v) / a + (vp - end) / a
                cruise = lr - (vp * vp - v * v) / (2 * a) - (vp * vp - end * end) / (2 * a)
                dur += max(cruise, 0.0) / vp
            out_f[k, 15] = t
            out_f[k, 16] = tr if k == first else 0.0
            out_f[k, 17] = slope if k == first else 0.0
            out_f[k, 18], out_f[k, 19], out_f[k, 20] = v, vp, end
            out_f[k, 21] = dur
            t += dur
            v = end
        t_next, ramp_next, slope_next = t, 0.0, 0.0
        if out_i[last, 2] == PARABOLIC and last + 1 < n:
            q = last + 1
            a_p, a_q = out_f[last, 3], out_f[q, 3]
            vb = min(math.sqrt(a_p * out_f[last, 1]), out_f[last, 2])
            vq = min(math.sqrt(a_q * out_f[q, 1]), out_f[q, 2])
            t_max = min(out_f[last, 1] / vb, out_f[q, 1] / vq)
            t_b = min(t_max, max(vb / a_p, vq / a_q))
            vb_p, vb_q = min(vb, t_b * a_p), min(vq, t_b * a_q)
            if out_f[last, 23] > 0.0:
                dot = min(max(np.sum(u1[out_i[last, 0]] * u0[out_i[q, 0]]), -1.0), 1.0)
                cos_t = math.cos(math.acos(-dot) / 2.0)
                if cos_t > math.cos(math.pi / 2.0 - 1e-3):
                    cap = 2.0 * math.sqrt(a_p * out_f[last, 23] / cos_t)
                    vb_p, vb_q = min(vb_p, cap), min(vb_q, cap)
            overlap = min(vb_p, out_f[last, 19]) / a_p
            # The second accelerates at its own rate from the blend's start (measured on
            # LinuxCNC 2.9: its blend target does not hold it back).
            slope_next = a_q
            # At most half of the next element is run in the ramp.
            overlap = min(overlap, math.sqrt(out_f[q, 1] / slope_next))
            ramp_next = overlap
            t_next = t - overlap
        first = last + 1
    return n


def plan_elements(
    length: FloatArray,
    target: FloatArray,
    vlimit: FloatArray,
    accel: FloatArray,
    u_start: FloatArray,
    u_end: FloatArray,
    corner: FloatArray,
    rotary: np.ndarray,
    circular: np.ndarray,
    rapid: np.ndarray,
    blends: np.ndarray,
    joined: np.ndarray,
    tolerance: FloatArray,
    dwell: FloatArray,
    acc_bound: FloatArray,
    vel_bound: FloatArray,
) -> Elements:
    """The elements of M moves that move, in order (see the module docstring): their
    ``length`` (mm, or deg when rotary-only), ``target`` speed (the feed within the axes'
    limits) and ``vlimit`` (the axes' limits alone), ``accel`` along them, unit directions
    ``u_start``, ``u_end`` (M, 3) in XYZ, the XYZ ``corner`` (M, 3) where each ends, which turn
    A or B (``rotary``), which are arcs (``circular``), which are rapids (``rapid``), which
    run under G64 (``blends``), which may join the next (``joined``: G64, and nothing between
    that stops the machine),
    their G64 ``tolerance`` (mm) and the ``dwell`` before each (s); ``acc_bound`` and
    ``vel_bound`` are the XYZ axes' limits."""
    m = length.size
    out_i = np.zeros((2 * m, 3), dtype=np.int64)
    out_f = np.zeros((2 * m, 24))
    f8 = np.ascontiguousarray
    n = run_small(
        _plan, m <= PYTHON_MOVES,
        f8(length, dtype=float), f8(target, dtype=float), f8(vlimit, dtype=float),
        f8(accel, dtype=float), f8(u_start, dtype=float), f8(u_end, dtype=float),
        f8(corner, dtype=float), f8(rotary, dtype=np.bool_), f8(circular, dtype=np.bool_),
        f8(rapid, dtype=np.bool_), f8(blends, dtype=np.bool_), f8(joined, dtype=np.bool_),
        f8(tolerance, dtype=float), f8(dwell, dtype=float), f8(acc_bound, dtype=float),
        f8(vel_bound, dtype=float), out_i, out_f,
    )  # fmt: skip
    oi, of = out_i[:n], out_f[:n]
    return Elements(
        move=oi[:, 0].copy(),
        arc=oi[:, 1] == 1,
        s0=of[:, 0].copy(),
        length=of[:, 1].copy(),
        centre=of[:, 5:8].copy(),
        e1=of[:, 8:11].copy(),
        e2=of[:, 11:14].copy(),
        radius=of[:, 14].copy(),
        t0=of[:, 15].copy(),
        ramp=of[:, 16].copy(),
        slope=of[:, 17].copy(),
        vs=of[:, 18].copy(),
        vp=of[:, 19].copy(),
        vf=of[:, 20].copy(),
        accel=of[:, 3].copy(),
        overlap_next=np.concatenate([of[1:, 16] > 0.0, [False]]),
        duration=of[:, 21].copy(),
    )
