"""Where to measure: N poses inside the workspace that make the head's parameters best
identifiable.

The criterion is **D-optimality**: the poses maximise log det of the information matrix JᵀJ
of the identification (:mod:`.identification`), restricted to the directions the data can
identify, with J's columns equilibrated over all candidates (so that metres and radians weigh
alike). Maximising the determinant minimises the volume of the parameters' confidence
ellipsoid, and the choice does not depend on how the parameters are scaled.

The candidates are random poses (z_tool, θ, ψ) that the head reaches with every Table 1 margin
at least ``inset_length`` (m) or ``inset_angle`` (rad) inside, and whose straight move from the
machine's home (the program's X0 Y0 Z0 A0 B0) stays as far inside at every sample: a program
that goes from any pose to another through the home is then inside throughout. The selection is
greedy (the candidate that most raises the determinant, by the rank-3 update
det(I + J_c·M⁻¹·J_cᵀ)), then Fedorov exchanges (a chosen pose swapped for a better candidate)
until none gains. The plan reports the criterion against the median of random plans of the same
size from the same candidates, and the standard uncertainties it predicts for the given noise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from powerhead.calibration.identification import CalibrationSettings, predict
from powerhead.calibration.measurements import Measurements
from powerhead.calibration.parameters import N_PARAMETERS, Frame, values_of
from powerhead.constraints.margins import margins_of
from powerhead.exceptions import InputError
from powerhead.kinematics.as_built_model import inverse_pose, solution_of
from powerhead.kinematics.attitude import attitude_from_nutation, nutation_from_attitude
from powerhead.kinematics.inverse import inverse_kinematics
from powerhead.robot.as_built import AsBuiltHead, as_built
from powerhead.robot.head import Head
from powerhead.robot.machine import Machine
from powerhead.types import FloatArray


@dataclass(frozen=True)
class PlanSettings:
    """How a plan is made.

    Attributes:
        candidates: how many feasible candidate poses to choose from.
        inset_length, inset_angle: how far inside every limit each pose and each move from the
            home stays, m and rad.
        segment_samples: samples of each move from the home that are checked.
        theta_max: the largest tilt tried, rad.
        axes: plan for measurements of the tool axis as well as the point.
        dwell: how long the program waits at each pose for the measurement, s.
        feed: the program's feed, mm/min.
        seed: the random generator's seed (a plan is reproducible).
    """

    candidates: int = 3000
    inset_length: float = 0.005
    inset_angle: float = math.radians(1.0)
    segment_samples: int = 24
    theta_max: float = math.radians(50.0)
    axes: bool = False
    dwell: float = 5.0
    feed: float = 1000.0
    seed: int = 0


@dataclass(frozen=True)
class MeasurementPlan:
    """N poses to measure at (head frame: m, rad), in the order the program visits them.

    Attributes:
        world: (N, 5) the program's X, Y, Z (mm), A, B (deg), as written in it.
        z_tool, theta, psi: (N,) the poses those coordinates command.
        readings: (N, 3) the legs the controller commands there, m.
        log_det: the criterion, log det of the information of the identifiable directions.
        log_det_random: its median over random plans of the same size.
        rank: how many parameter directions the plan identifies.
        condition_number: of the equilibrated Jacobian of the plan.
        predicted_sigma: (26,) standard uncertainties for ``noise`` m per coordinate (NaN where
            not identified).
        noise: the noise assumed, m.
    """

    world: FloatArray
    z_tool: FloatArray
    theta: FloatArray
    psi: FloatArray
    readings: FloatArray
    log_det: float
    log_det_random: float
    rank: int
    condition_number: float
    predicted_sigma: FloatArray
    noise: float

    @property
    def count(self) -> int:
        """N."""
        return int(self.z_tool.size)


def _world_poses(machine: Machine, world: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """(z_tool m, θ, ψ rad) of world rows X=Y=0, Z (mm), A, B (deg)."""
    theta, psi = nutation_from_attitude(np.radians(world[:, 3]), np.radians(world[:, 4]))
    return machine.z_zero - world[:, 2] / 1000.0, theta, psi


def _inside(
    asb: AsBuiltHead, z_tool: FloatArray, theta: FloatArray, psi: FloatArray, settings: PlanSettings
) -> np.ndarray:
    """True where a pose has every margin at least the inset inside (and is reachable)."""
    ok = (theta < math.pi / 2.0) & np.isfinite(z_tool)
    out = np.zeros(z_tool.size, dtype=bool)
    if not ok.any():
        return out
    idx = np.flatnonzero(ok)
    pose = inverse_pose(asb, z_tool=z_tool[idx], theta=theta[idx], psi=psi[idx])
    margins = margins_of(asb.head, solution_of(asb, pose))
    inset = np.array(
        [settings.inset_length if u == "m" else settings.inset_angle for u in margins.units]
    )
    slack = margins.values - inset[:, None]
    out[idx] = pose.converged & np.all(slack >= 0.0, axis=0)
    return out


def _moves_inside(
    asb: AsBuiltHead, machine: Machine, start: FloatArray, ends: FloatArray, settings: PlanSettings
) -> np.ndarray:
    """True for each end (M, 5) whose straight move from ``start`` (5,) stays inside."""
    s = np.linspace(0.0, 1.0, settings.segment_samples + 1)[1:]
    pts = start[None, None, :] + s[None, :, None] * (ends[:, None, :] - start[None, None, :])
    flat = pts.reshape(-1, 5)
    z, th, ps = _world_poses(machine, flat)
    inside = _inside(asb, z, th, ps, settings).reshape(ends.shape[0], -1)
    return np.asarray(inside.all(axis=1), dtype=bool)


def _round_world(world: FloatArray) -> FloatArray:
    out = world.copy()
    out[:, :3] = np.round(out[:, :3], 4)
    out[:, 3:] = np.round(out[:, 3:], 5)
    return out


def candidate_poses(asb: AsBuiltHead, machine: Machine, settings: PlanSettings) -> FloatArray:
    """Feasible candidates (C, 5) in world coordinates (module docstring)."""
    head = asb.head
    rng = np.random.default_rng(settings.seed)
    home = np.zeros(5)
    z0, t0, p0 = _world_poses(machine, home[None])
    if not _inside(asb, z0, t0, p0, settings)[0]:
        raise InputError(
            "machine.z_zero",
            machine.z_zero,
            "puts the machine's home (X0 Y0 Z0 A0 B0, level) outside the workspace (with the "
            f"plan's inset of {settings.inset_length * 1e3:g} mm): measurement moves start there",
        )
    lim = head.limits
    found: list[FloatArray] = []
    total = 0
    for _ in range(40):
        n = 4 * settings.candidates
        theta = settings.theta_max * np.sqrt(rng.uniform(0.0, 1.0, n))
        psi = rng.uniform(0.0, 2.0 * math.pi, n)
        zp = rng.uniform(lim.q_min * 0.9, lim.q_max, n)
        z_tool = zp + head.e * np.cos(theta)
        alpha, beta = attitude_from_nutation(theta, psi)
        world = np.stack(
            [
                np.zeros(n),
                np.zeros(n),
                (machine.z_zero - z_tool) * 1000.0,
                np.degrees(alpha),
                np.degrees(beta),
            ],
            axis=1,
        )
        world = _round_world(world)
        z, th, ps = _world_poses(machine, world)
        ok = _inside(asb, z, th, ps, settings)
        world = world[ok]
        if world.size:
            world = world[_moves_inside(asb, machine, home, world, settings)]
        found.append(world)
        total += world.shape[0]
        if total >= settings.candidates:
            break
    cands = np.concatenate(found)[: settings.candidates]
    if cands.shape[0] < 10:
        raise InputError(
            "workspace",
            cands.shape[0],
            "candidate poses found inside the limits with the plan's inset: too few to plan",
        )
    return cands


def _information_rows(
    asb: AsBuiltHead, machine: Machine, world: FloatArray, settings: PlanSettings, noise: float
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Per-candidate rows (C, rows, r) of the equilibrated Jacobian in the identifiable
    directions, the column norms (26,) and the directions (26, r)."""
    head = asb.head
    z, th, ps = _world_poses(machine, world)
    readings = inverse_kinematics(head, z_tool=z, theta=th, psi=ps).q
    values = values_of(head, asb.joints, Frame(np.eye(3), np.zeros(3)))
    meas = Measurements(
        readings, np.zeros_like(readings), np.zeros_like(readings) if settings.axes else None
    )
    calib = CalibrationSettings(point_sigma=noise)
    jac = predict(head, values, meas, True, settings.axes).jacobian
    assert jac is not None
    rows = 6 if settings.axes else 3
    weights = np.tile([noise] * 3 + [calib.axis_sigma] * (rows - 3), world.shape[0])
    jac = jac / weights[:, None]
    norms = np.linalg.norm(jac, axis=0)
    seen = norms > 1e-300 * max(1.0, float(norms.max()))
    scaled = np.zeros_like(jac)
    scaled[:, seen] = jac[:, seen] / norms[seen]
    _, s, vt = np.linalg.svd(scaled[:, seen], full_matrices=False)
    keep = s >= calib.rank_ratio * s[0]
    dirs = np.zeros((N_PARAMETERS, int(keep.sum())))
    dirs[seen] = vt[keep].T
    per = (scaled @ dirs).reshape(world.shape[0], rows, -1)
    return per, np.where(seen, norms, np.inf), dirs


def _logdet(m: FloatArray) -> float:
    sign, value = np.linalg.slogdet(m)
    return float(value) if sign > 0 else -math.inf


def plan_measurements(
    head: Head | AsBuiltHead,
    count: int,
    machine: Machine | None = None,
    settings: PlanSettings | None = None,
    noise: float = 10e-6,
) -> MeasurementPlan:
    """A D-optimal plan of ``count`` poses (module docstring)."""
    settings = settings or PlanSettings()
    machine = machine or Machine()
    asb = as_built(head)
    if not 9 <= count <= 10000:
        raise InputError("--plan", count, "must be a number of poses from 9 to 10000 (40 is usual)")
    cands = candidate_poses(asb, machine, settings)
    if cands.shape[0] < count:
        raise InputError(
            "--plan",
            count,
            f"asks for more poses than the {cands.shape[0]} candidates found inside",
        )
    per, norms, dirs = _information_rows(asb, machine, cands, settings, noise)
    r = per.shape[2]
    ridge = 1e-9 * float(np.einsum("cki,cki->", per, per)) / (r * cands.shape[0])
    chosen: list[int] = []
    info = ridge * np.eye(r)
    for _ in range(count):
        inv = np.linalg.inv(info)
        gain = np.linalg.det(np.eye(per.shape[1]) + per @ inv @ per.transpose(0, 2, 1))
        gain[chosen] = -np.inf
        best = int(np.argmax(gain))
        chosen.append(best)
        info = info + per[best].T @ per[best]
    for _ in range(10):
        improved = False
        for slot in range(count):
            out = chosen[slot]
            reduced = info - per[out].T @ per[out]
            inv = np.linalg.inv(reduced)
            gain = np.linalg.det(np.eye(per.shape[1]) + per @ inv @ per.transpose(0, 2, 1))
            gain[chosen] = -np.inf
            best = int(np.argmax(gain))
            now = _logdet(info)
            trial = reduced + per[best].T @ per[best]
            if _logdet(trial) > now + 1e-9:
                chosen[slot] = best
                info = trial
                improved = True
        if not improved:
            break
    rng = np.random.default_rng(settings.seed + 1)
    random_dets = []
    for _ in range(21):
        pick = rng.choice(cands.shape[0], count, replace=False)
        m = np.einsum("cki,ckj->ij", per[pick], per[pick])
        random_dets.append(_logdet(m))
    order = _visit_order(cands[chosen])
    world = cands[chosen][order]
    sel = per[np.array(chosen)[order]]
    info = np.einsum("cki,ckj->ij", sel, sel)
    s = np.linalg.svd(sel.reshape(-1, r), compute_uv=False)
    cov = dirs @ np.linalg.inv(info) @ dirs.T / np.outer(norms, norms)
    sigma = np.sqrt(np.maximum(np.diag(cov), 0.0))
    sigma = np.where(np.isfinite(norms), sigma, np.nan)
    z, th, ps = _world_poses(machine, world)
    return MeasurementPlan(
        world=world,
        z_tool=z,
        theta=th,
        psi=ps,
        readings=inverse_kinematics(asb.head, z_tool=z, theta=th, psi=ps).q,
        log_det=_logdet(info),
        log_det_random=float(np.median(random_dets)),
        rank=r,
        condition_number=float(s[0] / s[-1]),
        predicted_sigma=sigma,
        noise=noise,
    )


def _visit_order(world: FloatArray) -> np.ndarray:
    """A short tour from the home through every pose (nearest neighbour in Z/100 mm, A and
    B/10°)."""
    scaled = world[:, 2:] / np.array([100.0, 10.0, 10.0])
    left = list(range(world.shape[0]))
    here = np.zeros(3)
    order = []
    while left:
        d = np.linalg.norm(scaled[left] - here, axis=1)
        k = left.pop(int(np.argmin(d)))
        order.append(k)
        here = scaled[k]
    return np.array(order)


def plan_program(
    asb: AsBuiltHead | Head,
    plan: MeasurementPlan,
    machine: Machine | None = None,
    settings: PlanSettings | None = None,
) -> str:
    """The plan as a G-code program for the machine (mm, deg): from the home to each pose,
    directly where that move stays inside and through the home otherwise, a dwell at each for
    the measurement, and back home."""
    settings = settings or PlanSettings()
    machine = machine or Machine()
    asb = as_built(asb)
    feed = f"F{settings.feed:g}"

    def move(w: FloatArray) -> str:
        return f"G1 X0 Y0 Z{w[2]:.4f} A{w[3]:.5f} B{w[4]:.5f} {feed}"

    lines = [
        f"(powerhead calibrate --plan {plan.count}: where to measure the head {asb.name})",
        f"(D-optimal: log det {plan.log_det:.2f} against {plan.log_det_random:.2f} for random "
        "poses)",
        f"(at each pose the machine waits {settings.dwell:g} s: measure the tool point and the "
        "leg readings then)",
        "G21 G90 G94 G17",
        f"G1 X0 Y0 Z0 A0 B0 {feed}",
    ]
    here = np.zeros(5)
    home = np.zeros(5)
    for k, w in enumerate(plan.world, start=1):
        if not _moves_inside(asb, machine, here, w[None, :], settings)[0]:
            lines.append(move(home))
        lines += [f"(pose {k} of {plan.count})", move(w), f"G4 P{settings.dwell:g}"]
        here = w
    lines += [move(home), "M2", ""]
    return "\n".join(lines)


def plan_table(plan: MeasurementPlan) -> str:
    """The plan as CSV: each pose's program coordinates, head pose and commanded legs."""
    header = "pose,X_mm,Y_mm,Z_mm,A_deg,B_deg,z_tool_mm,theta_deg,psi_deg,rho1_mm,rho2_mm,rho3_mm"
    rows = [
        "# powerhead calibrate --plan: D-optimal measurement poses (the legs are those the "
        "controller commands)",
        header,
    ]
    for k in range(plan.count):
        w = plan.world[k]
        cells = [str(k + 1), *(repr(float(x)) for x in w)]
        cells += [
            repr(float(plan.z_tool[k] * 1e3)),
            repr(float(np.degrees(plan.theta[k]))),
            repr(float(np.degrees(plan.psi[k]))),
        ]
        cells += [repr(float(x * 1e3)) for x in plan.readings[k]]
        rows.append(",".join(cells))
    return "\n".join(rows) + "\n"
