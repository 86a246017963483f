"""The workspace of a head (the paper's Section 2): discretisation plus boundary search.

Poses are (z_platform, θ, ψ). The space is cut into z slices and, in each, into ψ rays; along
every ray θ is sampled on a grid from 0 to a search limit, and every change of feasibility
between two grid points is refined by bisection down to a tolerance (the quasi-spherical
boundary search). A ray may have several feasible intervals: for z_platform above about
0.767 m the table limit z_tool ≤ 1.25 m excludes small θ, so the interval starts at an
*entry* crossing, not at 0.

- The **reachable** workspace is every pose with all margins >= 0; θ_max(z, ψ) is the end of
  the last feasible interval of the ray.
- The **dexterous** workspace is, for each z, the largest θ feasible at every ψ (the maximum of
  the intersection over ψ of the rays' feasible sets; its minimum is reported too).
- The **volume** of the tool-point workspace is ∫∫∫ |∂(x_P, y_P)/∂(θ, ψ)| dθ dψ dz over the
  reachable set (∂z_P/∂z_platform = 1), by Gauss–Legendre on each feasible interval; for a
  head as built, |det ∂P/∂(z_platform, θ, ψ)| (:mod:`~powerhead.workspace.pose_model`).

Each boundary point records the constraint that is violated just outside it.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from powerhead.chunks import map_chunks
from powerhead.constraints.margins import MARGIN_FAMILY, MARGIN_NAMES
from powerhead.exceptions import UnreachableError
from powerhead.margin_rule import ordered, smallest_rows
from powerhead.robot.as_built import AsBuiltHead
from powerhead.robot.head import Head
from powerhead.types import FloatArray
from powerhead.workspace.pose_model import PoseModel
from powerhead.workspace.pose_model import tool_xy_jacobian_det as tool_xy_jacobian_det

IntArray = NDArray[np.intp]
BoolArray = NDArray[np.bool_]


@dataclass(frozen=True)
class Resolution:
    """Sampling of the workspace computation.

    Attributes:
        name: label.
        n_z: z_platform slices.
        n_psi: ψ rays per slice, uniform over [0, 2π).
        n_theta: θ grid points per ray, from 0 to ``theta_search_max``.
        theta_tol: bisection tolerance on θ, in rad.
        theta_search_max: largest θ searched, in rad.
    """

    name: str
    n_z: int
    n_psi: int
    n_theta: int
    theta_tol: float
    theta_search_max: float = math.radians(70.0)


RESOLUTIONS = {
    "coarse": Resolution("coarse", 27, 72, 71, 1e-6),
    "default": Resolution("default", 81, 180, 141, 1e-8),
    "fine": Resolution("fine", 161, 360, 281, 1e-10),
}


@dataclass(frozen=True)
class Workspace:
    """Result of :func:`compute_workspace`. Angles in rad, lengths in m.

    Attributes:
        head: the head.
        resolution: the sampling used.
        z: (n_z,) slice heights z_platform.
        psi: (n_psi,) ray angles.
        theta_grid: (n_theta,) grid along each ray.
        feasible_grid: (n_z, n_psi, n_theta) feasibility at the grid points.
        boundary_z_index, boundary_psi_index: (M,) slice and ray of each boundary point.
        boundary_theta: (M,) θ of each boundary point (feasible side, within theta_tol).
        boundary_kind: (M,) +1 where θ leaves the workspace (exit), −1 where it enters.
        boundary_binding: (M,) row index (MARGIN_NAMES) of the constraint violated outside.
        reachable_theta_max: (n_z, n_psi) end of the last feasible interval (NaN: none).
        dexterous_theta_max, dexterous_theta_min: (n_z,) ends of the all-ψ feasible set.
        dexterous_binding: (n_z,) binding row at dexterous_theta_max (−1: none).
        volume_tool: volume of the tool-point workspace, m³.
        n_evaluated: poses evaluated.
        as_built: the head as built whose workspace this is (``head`` is its drawing), or None
            for the drawing's head.
    """

    head: Head
    resolution: Resolution
    z: FloatArray
    psi: FloatArray
    theta_grid: FloatArray
    feasible_grid: BoolArray
    boundary_z_index: IntArray
    boundary_psi_index: IntArray
    boundary_theta: FloatArray
    boundary_kind: IntArray
    boundary_binding: IntArray
    reachable_theta_max: FloatArray
    dexterous_theta_max: FloatArray
    dexterous_theta_min: FloatArray
    dexterous_binding: IntArray
    volume_tool: float
    n_evaluated: int
    as_built: AsBuiltHead | None = None

    @property
    def model(self) -> PoseModel:
        """How this workspace's poses are judged and placed (the drawing's or the head as
        built's)."""
        return PoseModel(self.head, self.as_built)

    @property
    def boundary_z(self) -> FloatArray:
        return self.z[self.boundary_z_index]

    @property
    def boundary_psi(self) -> FloatArray:
        return self.psi[self.boundary_psi_index]

    def binding_counts(self, kind: int | None = None) -> dict[str, int]:
        """Boundary points per constraint family (all, exits only (+1) or entries (−1))."""
        sel = (
            self.boundary_binding
            if kind is None
            else self.boundary_binding[self.boundary_kind == kind]
        )
        out: dict[str, int] = {}
        for idx in sel:
            fam = MARGIN_FAMILY[int(idx)]
            out[fam] = out.get(fam, 0) + 1
        return dict(sorted(out.items(), key=lambda kv: -kv[1]))


def _min_margin_fn(model: PoseModel) -> Callable[[FloatArray, FloatArray, FloatArray], FloatArray]:
    def fn(z: FloatArray, theta: FloatArray, psi: FloatArray) -> FloatArray:
        return ordered(smallest_rows(model.margins(z, theta, psi))[1])

    return fn


def _binding_fn(model: PoseModel) -> Callable[[FloatArray, FloatArray, FloatArray], FloatArray]:
    def fn(z: FloatArray, theta: FloatArray, psi: FloatArray) -> FloatArray:
        return smallest_rows(model.margins(z, theta, psi))[0].astype(float)

    return fn


def min_margin(
    head: Head | AsBuiltHead | PoseModel, z: FloatArray, theta: FloatArray, psi: FloatArray
) -> FloatArray:
    """Smallest margin of each pose (−inf where undefined), evaluated in chunks; inputs (N,)."""
    model = head if isinstance(head, PoseModel) else PoseModel.of(head)
    return map_chunks(_min_margin_fn(model), z, theta, psi, rows=0)


def _z_search_range(model: PoseModel, res: Resolution) -> tuple[float, float]:
    """Feasible z_platform range, found on a probe grid and refined by bisection (m)."""
    head = model.head
    lim = head.limits
    lo, hi = 0.02, lim.q_max + head.a + head.b
    probe_psi = np.linspace(0.0, 2.0 * math.pi, 24, endpoint=False)
    probe_theta = np.linspace(0.0, res.theta_search_max, 61)
    grid_t, grid_p = np.meshgrid(probe_theta, probe_psi, indexing="ij")
    pt, pp = grid_t.ravel(), grid_p.ravel()

    def any_feasible(z: float) -> bool:
        return bool((min_margin(model, np.full(pt.shape, z), pt, pp) >= 0.0).any())

    zs = np.linspace(lo, hi, 241)
    ok = np.array([any_feasible(float(z)) for z in zs])
    if not ok.any():
        raise UnreachableError(
            f"head {head.name!r}: no pose satisfies every Table 1 limit (searched z_platform "
            f"{lo:.3f}..{hi:.3f} m, θ 0..{math.degrees(res.theta_search_max):.0f}°); check "
            "the limits in the head description"
        )
    first, last = int(np.flatnonzero(ok)[0]), int(np.flatnonzero(ok)[-1])

    def refine(outside: float, inside: float) -> float:
        for _ in range(40):
            mid = 0.5 * (outside + inside)
            if any_feasible(mid):
                inside = mid
            else:
                outside = mid
        return inside

    z_lo = zs[first] if first == 0 else refine(float(zs[first - 1]), float(zs[first]))
    z_hi = zs[last] if last == len(zs) - 1 else refine(float(zs[last + 1]), float(zs[last]))
    return float(z_lo), float(z_hi)


def compute_workspace(
    head: Head | AsBuiltHead,
    resolution: Resolution | str = "default",
    progress: Callable[[int], None] | None = None,
    z_slices: FloatArray | None = None,
) -> Workspace:
    """Reachable and dexterous workspace of ``head``, a drawing's head or a head as built (see
    the module docstring and :mod:`~powerhead.workspace.pose_model`).

    ``z_slices`` (m) replaces the slices spread over the feasible z range, e.g. to study given
    heights; the volume is then the integral between the first and the last of them.

    Raises:
        UnreachableError: the limits admit no pose.
    """
    res = RESOLUTIONS[resolution] if isinstance(resolution, str) else resolution
    model = PoseModel.of(head)
    if z_slices is None:
        z_lo, z_hi = _z_search_range(model, res)
        z = np.linspace(z_lo, z_hi, res.n_z)
    else:
        z = np.asarray(z_slices, dtype=float)
        res = Resolution(
            res.name, z.size, res.n_psi, res.n_theta, res.theta_tol, res.theta_search_max
        )
    psi = np.linspace(0.0, 2.0 * math.pi, res.n_psi, endpoint=False)
    theta = np.linspace(0.0, res.theta_search_max, res.n_theta)
    shape = (res.n_z, res.n_psi, res.n_theta)
    gz, gp, gt = (a.ravel() for a in np.meshgrid(z, psi, theta, indexing="ij"))
    feasible = (min_margin(model, gz, gt, gp) >= 0.0).reshape(shape)
    n_eval = gz.size
    if progress is not None:
        progress(1)
    if feasible[:, :, -1].any():
        raise UnreachableError(
            f"head {model.head.name!r}: poses are feasible at the search limit θ = "
            f"{math.degrees(res.theta_search_max):.0f}°; raise Resolution.theta_search_max"
        )

    # Crossings between grid neighbours, refined by bisection (all at once).
    iz, ip, j = np.nonzero(feasible[:, :, :-1] != feasible[:, :, 1:])
    lo, hi = theta[j].copy(), theta[j + 1].copy()
    lo_feasible = feasible[iz, ip, j]
    zc, pc = z[iz], psi[ip]
    n_iter = max(1, math.ceil(math.log2((theta[1] - theta[0]) / res.theta_tol)))
    for _ in range(n_iter):
        mid = 0.5 * (lo + hi)
        mid_ok = min_margin(model, zc, mid, pc) >= 0.0
        same = mid_ok == lo_feasible
        lo = np.where(same, mid, lo)
        hi = np.where(same, hi, mid)
        n_eval += mid.size
    if progress is not None:
        progress(1)
    b_theta = np.where(lo_feasible, lo, hi)
    outside = np.where(lo_feasible, hi, lo)
    kind = np.where(lo_feasible, 1, -1).astype(np.intp)
    binding = map_chunks(_binding_fn(model), zc, outside, pc, rows=0).astype(np.intp)

    intervals = _intervals(feasible, theta, iz, ip, b_theta, kind)
    reach_max = np.full((res.n_z, res.n_psi), np.nan)
    for (kz, kp), ivs in intervals.items():
        reach_max[kz, kp] = ivs[-1][1]
    dex_max, dex_min, dex_bind = _dexterous(res, intervals, iz, ip, b_theta, kind, binding)
    volume = _volume(model, z, psi, intervals)
    if progress is not None:
        progress(1)
    return Workspace(
        head=model.head,
        resolution=res,
        z=z,
        psi=psi,
        theta_grid=theta,
        feasible_grid=feasible,
        boundary_z_index=iz.astype(np.intp),
        boundary_psi_index=ip.astype(np.intp),
        boundary_theta=b_theta,
        boundary_kind=kind,
        boundary_binding=binding,
        reachable_theta_max=reach_max,
        dexterous_theta_max=dex_max,
        dexterous_theta_min=dex_min,
        dexterous_binding=dex_bind,
        volume_tool=volume,
        n_evaluated=int(n_eval),
        as_built=model.as_built,
    )


def _intervals(
    feasible: BoolArray,
    theta: FloatArray,
    iz: IntArray,
    ip: IntArray,
    b_theta: FloatArray,
    kind: IntArray,
) -> dict[tuple[int, int], list[tuple[float, float]]]:
    """Feasible θ intervals of every ray that has one, from the grid and the crossings."""
    events: dict[tuple[int, int], list[tuple[float, int]]] = {}
    for a, b, t, k in zip(iz.tolist(), ip.tolist(), b_theta.tolist(), kind.tolist(), strict=True):
        events.setdefault((a, b), []).append((t, k))
    out: dict[tuple[int, int], list[tuple[float, float]]] = {}
    starts = np.argwhere(feasible[:, :, 0])
    for a, b in starts.tolist():
        events.setdefault((a, b), [])
    for key, evs in events.items():
        start = 0.0 if feasible[key[0], key[1], 0] else None
        ivs: list[tuple[float, float]] = []
        for t, k in evs:
            if k < 0:
                start = t
            elif start is not None:
                ivs.append((start, t))
                start = None
        if ivs:
            out[key] = ivs
    return out


def _dexterous(
    res: Resolution,
    intervals: dict[tuple[int, int], list[tuple[float, float]]],
    iz: IntArray,
    ip: IntArray,
    b_theta: FloatArray,
    kind: IntArray,
    binding: IntArray,
) -> tuple[FloatArray, FloatArray, IntArray]:
    """Per slice: max and min of the θ set feasible at every ψ, and the binding row at the max."""
    n_k = max((len(v) for v in intervals.values()), default=1)
    lo = np.full((res.n_z, res.n_psi, n_k), np.nan)
    hi = np.full((res.n_z, res.n_psi, n_k), np.nan)
    for (a, b), ivs in intervals.items():
        for k, (x, y) in enumerate(ivs):
            lo[a, b, k], hi[a, b, k] = x, y
    dex_max = np.full(res.n_z, np.nan)
    dex_min = np.full(res.n_z, np.nan)
    dex_bind = np.full(res.n_z, -1, dtype=np.intp)
    for a in range(res.n_z):
        cand = np.unique(np.concatenate([lo[a].ravel(), hi[a].ravel()]))
        cand = cand[np.isfinite(cand)]
        if cand.size == 0:
            continue
        c = cand[:, None, None]
        inside = ((lo[a][None] <= c) & (c <= hi[a][None])).any(axis=2).all(axis=1)
        if not inside.any():
            continue
        dex_max[a] = cand[inside].max()
        dex_min[a] = cand[inside].min()
        sel = (iz == a) & (kind == 1) & (b_theta == dex_max[a])
        if sel.any():
            dex_bind[a] = binding[np.flatnonzero(sel)[0]]
    return dex_max, dex_min, dex_bind


_GL_X, _GL_W = np.polynomial.legendre.leggauss(8)


def _volume(
    model: PoseModel,
    z: FloatArray,
    psi: FloatArray,
    intervals: dict[tuple[int, int], list[tuple[float, float]]],
) -> float:
    """∫ |det| dθ dψ dz over the reachable set (trapezoid in z, uniform ψ), in m³."""
    if not intervals:
        return 0.0
    keys, los, his = [], [], []
    for key, ivs in intervals.items():
        for x, y in ivs:
            keys.append(key)
            los.append(x)
            his.append(y)
    k = np.asarray(keys)
    lo, hi = np.asarray(los), np.asarray(his)
    half = 0.5 * (hi - lo)
    mid = 0.5 * (hi + lo)
    th = mid[:, None] + half[:, None] * _GL_X[None, :]
    ps = psi[k[:, 1]][:, None] * np.ones_like(th)
    zs = z[k[:, 0]][:, None] * np.ones_like(th)
    integral = (model.volume_element(zs, th, ps) * _GL_W[None, :]).sum(axis=1) * half
    area = np.zeros((z.size, psi.size))
    np.add.at(area, (k[:, 0], k[:, 1]), integral)
    per_slice = area.sum(axis=1) * (2.0 * math.pi / psi.size)
    if z.size == 1:
        return 0.0
    return float(np.trapezoid(per_slice, z))


def dexterous_volume(ws: Workspace) -> float:
    """Volume (m³) of the tool points of the dexterous workspace: at each height every ψ over
    θ ∈ [dexterous_theta_min, dexterous_theta_max], ∫ |det| dθ dψ dz (Gauss-Legendre in θ,
    uniform ψ, trapezoid in z; 0 where a slice has no dexterous range)."""
    lo, hi = ws.dexterous_theta_min, ws.dexterous_theta_max
    ok = np.isfinite(lo) & np.isfinite(hi) & (hi > lo)
    if ws.z.size < 2 or not ok.any():
        return 0.0
    half = np.where(ok, 0.5 * (hi - lo), 0.0)
    mid = np.where(ok, 0.5 * (hi + lo), 0.0)
    th = mid[:, None, None] + half[:, None, None] * _GL_X[None, None, :]
    full = (ws.z.size, ws.psi.size, _GL_X.size)
    ps = np.broadcast_to(ws.psi[None, :, None], full)
    zs = np.broadcast_to(ws.z[:, None, None], full)
    det = ws.model.volume_element(zs, np.broadcast_to(th, full), ps)
    per_slice = (det * _GL_W).sum(axis=2).mean(axis=1) * 2.0 * math.pi * half
    return float(np.trapezoid(per_slice, ws.z))


def binding_name(index: int) -> str:
    """Name of a margin row, or "none" for −1."""
    return MARGIN_NAMES[index] if index >= 0 else "none"
