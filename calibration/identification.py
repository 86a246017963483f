"""Identification of a head's geometry from measurements, by nonlinear least squares.

The model of measurement k: the legs' readings ρ_k give, through the as-built forward
kinematics, the tool point P_k and the platform rotation R_k (static frame); the instrument
sees them in its own frame as m_k = R_Tᵀ·(P_k − t_T) and, when it measures the axis, as
a_k = R_Tᵀ·R_k·w. The residuals are the differences from the measured values, weighted by the
measurement's standard deviations (``point_sigma`` m, ``axis_sigma`` rad).

The identification Jacobian is analytic. The forward kinematics' equations F(x; p) = 0
(:mod:`powerhead.kinematics.as_built_model`) give dx/dp = −(∂F/∂x)⁻¹·∂F/∂p by the implicit
function theorem, with x the pose increment (δP, ω); the instrument's frame enters m_k directly.

The solver is Levenberg–Marquardt on equilibrated columns (each divided by its norm), with the
step taken in the span of the singular vectors whose singular value is at least
``rank_ratio`` times the largest: a direction the data cannot tell (a parameter they do not
depend on, such as the spindle axis when only points are measured, or a combination that moves
no measurement) is not moved from where it starts, the drawing, and the result names it. The
standard uncertainties are those of the identified subspace,
σ̂²·D·V·S⁻²·Vᵀ·D with σ̂² the variance factor (the weighted residuals' sum of squares over the
redundancy). Outliers are measurements whose point residual lies beyond the χ²(3) quantile of
probability 1 − ``outlier_alpha``/K against a robust scale (the median residual over the χ²(3)
median, corrected for the fit's redundancy); they are set aside and the fit repeated until none
is left, at most ``max_outlier_share`` of them.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np
from scipy.stats import chi2  # type: ignore[import-untyped]

from powerhead.calibration.measurements import Measurements
from powerhead.calibration.parameters import (
    A_SLICE,
    B_SLICE,
    N_PARAMETERS,
    OFFSET_SLICE,
    P_SLICE,
    PARAMETER_NAMES,
    PARAMETER_UNITS,
    TRACKER_R_SLICE,
    TRACKER_T_SLICE,
    TRIANGLE_DERIVATIVE,
    W_SLICE,
    AxisBasis,
    Frame,
    joints_of,
    lean_derivatives,
    rotation_vector,
    tracker_of,
    values_of,
)
from powerhead.exceptions import ConvergenceError, InputError
from powerhead.kinematics.as_built_model import (
    forward_pose,
    leg_state,
    length_rows,
    plane_rows,
    rotation_exp,
    skew,
)
from powerhead.robot.as_built import MAX_DEVIATION, AsBuiltHead, as_built
from powerhead.robot.head import Head
from powerhead.types import FloatArray

_EZ, _EX, _EY = np.eye(3)[2], np.eye(3)[0], np.eye(3)[1]


@dataclass(frozen=True)
class CalibrationSettings:
    """How the identification runs.

    Attributes:
        point_sigma: the standard deviation of a measured coordinate, m (weights only: the
            uncertainties use the variance factor the residuals give).
        axis_sigma: that of a measured axis component, rad.
        rank_ratio: the smallest singular value, over the largest, of an identifiable direction.
        max_iterations: Levenberg–Marquardt steps before the fit is given up.
        outlier_alpha: the probability that any of K good measurements is taken for an outlier.
        max_outlier_share: the largest share of the measurements that may be set aside.
    """

    point_sigma: float = 10e-6
    axis_sigma: float = 20e-6
    rank_ratio: float = 1e-7
    max_iterations: int = 60
    outlier_alpha: float = 0.01
    max_outlier_share: float = 0.2


@dataclass(frozen=True)
class Combination:
    """A parameter combination the data cannot identify: ``terms`` ((name, weight), ...) of a
    unit vector in the equilibrated parameters, and why it is fixed."""

    terms: tuple[tuple[str, float], ...]
    reason: str

    def text(self) -> str:
        """``0.71·n1_r − 0.70·offset1: why``."""
        parts = [f"{w:+.2f}·{n}" for n, w in self.terms]
        return " ".join(parts) + f": {self.reason}"


@dataclass(frozen=True)
class CalibrationResult:
    """What a calibration found.

    Attributes:
        head: the head as built that the measurements identify (canonical frames).
        static_T_tracker: the measuring frame's pose in the head's static frame.
        values, sigma: (26,) the parameters and their standard uncertainties (NaN where not
            identified), in :data:`~powerhead.calibration.parameters.PARAMETER_UNITS`.
        identified: (26,) False for parameters the data do not determine.
        fixed: the combinations the data cannot identify, kept at the drawing's values.
        weakest: the identified combination the data determine least well (the singular
            vector of the smallest kept singular value): where more or other poses help most.
        singular_values: the equilibrated Jacobian's singular values, largest first.
        condition_number: largest over smallest identifiable singular value.
        rank: the number of identified directions.
        variance_factor: σ̂², the weighted residuals' sum of squares over the redundancy (1 when
            the given sigmas are right).
        residual_before: (K,) |m_k − model| of the drawing with only the measuring frame fitted, m.
        residual_after: (K,) the same for the calibrated head, m.
        used: (K,) False for the outliers set aside.
        lines: (K,) each measurement's line in its file.
        iterations: the Levenberg–Marquardt steps of the last fit.
    """

    head: AsBuiltHead
    static_T_tracker: Frame
    values: FloatArray
    sigma: FloatArray
    identified: np.ndarray
    fixed: tuple[Combination, ...]
    weakest: Combination
    singular_values: FloatArray
    condition_number: float
    rank: int
    variance_factor: float
    residual_before: FloatArray
    residual_after: FloatArray
    used: np.ndarray
    lines: tuple[int, ...]
    iterations: int
    names: tuple[str, ...] = field(default=PARAMETER_NAMES)

    def rms(self, residual: FloatArray) -> float:
        """The RMS per coordinate (m) of residual norms over the measurements used."""
        r = residual[self.used]
        return float(math.sqrt(np.mean(r * r) / 3.0))

    def outliers(self) -> tuple[tuple[int, float], ...]:
        """(line, residual m) of every measurement set aside."""
        return tuple(
            (self.lines[k], float(self.residual_after[k])) for k in np.flatnonzero(~self.used)
        )

    def as_dict(self) -> dict[str, object]:
        """A JSON-ready summary (m and rad)."""
        params = {
            name: {
                "value": float(v),
                "sigma": None if not math.isfinite(s) else float(s),
                "unit": unit,
                "identified": bool(ok),
            }
            for name, v, s, unit, ok in zip(
                self.names, self.values, self.sigma, PARAMETER_UNITS, self.identified, strict=True
            )
        }
        return {
            "parameters": params,
            "static_T_tracker": {
                "rotation": self.static_T_tracker.rotation.tolist(),
                "translation_m": self.static_T_tracker.translation.tolist(),
            },
            "not_identifiable": [c.text() for c in self.fixed],
            "weakest_identified": self.weakest.text(),
            "singular_values": self.singular_values.tolist(),
            "condition_number": self.condition_number,
            "rank": self.rank,
            "variance_factor": self.variance_factor,
            "measurements": int(self.used.size),
            "rms_before_m": self.rms(self.residual_before),
            "rms_after_m": self.rms(self.residual_after),
            "max_after_m": float(self.residual_after[self.used].max()),
            "outliers": [{"line": n, "residual_m": r} for n, r in self.outliers()],
            "iterations": self.iterations,
        }


@dataclass(frozen=True)
class Prediction:
    """The model's view of K measurements: points (K, 3), axes (K, 3) in the measuring frame,
    and the weighted residuals' Jacobian (rows, 26) when asked for."""

    points: FloatArray
    axes: FloatArray
    jacobian: FloatArray | None


def predict(
    head: Head, values: FloatArray, meas: Measurements, jacobian: bool, with_axes: bool
) -> Prediction:
    """The measurements a parameter vector predicts, and d(prediction)/d(parameters): point
    rows (3 per measurement) first, then axis rows (3 per measurement) when ``with_axes``."""
    asb = AsBuiltHead(head, joints_of(head, values))
    pose = forward_pose(asb, meas.readings)
    if not pose.converged.all():
        k = int(np.flatnonzero(~pose.converged)[0])
        raise ConvergenceError(
            f"the head's forward kinematics at the readings of line {meas.lines[k]}",
            float(pose.residual[k]),
            1e-12,
        )
    tracker = tracker_of(values)
    rt = tracker.rotation
    p, rot = pose.tool_point, pose.static_R_platform
    _, n_axes, _, offset, _, w_platform = asb.joints.arrays()
    m_pt = (p - tracker.translation) @ rt
    w_static = rot @ w_platform
    m_ax = w_static @ rt
    if not jacobian:
        return Prediction(m_pt, m_ax, None)

    k_count = p.shape[0]
    legs = leg_state(asb, p, rot)
    q = meas.readings + offset[None, :]
    _, jf = plane_rows(asb, legs)
    _, jg = length_rows(legs, q)
    jx = np.concatenate([jf, jg], axis=1)  # (K, 6, 6)
    big_l = legs.big_l
    f_p = np.zeros((k_count, 6, N_PARAMETERS))
    # Base triangle: B_i moves by dB.
    d_tri = TRIANGLE_DERIVATIVE
    f_p[:, 0:3, B_SLICE] = -np.einsum("ix,ixp->ip", n_axes, d_tri)[None]
    f_p[:, 3:6, B_SLICE] = -2.0 * np.einsum("kix,ixp->kip", big_l, d_tri)
    # Revolute axes: n_i leans.
    basis = AxisBasis.of(head)
    lean = values[3:9].reshape(3, 2)
    dn_r, dn_z = lean_derivatives(basis.n0, basis.n_r, basis.n_z, lean[:, 0], lean[:, 1])
    for i in range(3):
        f_p[:, i, 3 + 2 * i] = big_l[:, i] @ dn_r[i]
        f_p[:, i, 4 + 2 * i] = big_l[:, i] @ dn_z[i]
    # Platform triangle: A_i moves by R·dA.
    r_da = np.einsum("kxy,iyp->kixp", rot, d_tri)
    f_p[:, 0:3, A_SLICE] = np.einsum("ix,kixp->kip", n_axes, r_da)
    f_p[:, 3:6, A_SLICE] = 2.0 * np.einsum("kix,kixp->kip", big_l, r_da)
    # Offsets: g_i = |L_i|² − (ρ_i + offset_i)².
    for i in range(3):
        f_p[:, 3 + i, OFFSET_SLICE.start + i] = -2.0 * q[:, i]
    # Tool point: A_i = P + R·(A_i − P) in the platform frame.
    f_p[:, 0:3, P_SLICE] = -np.einsum("ix,kxy->kiy", n_axes, rot)
    f_p[:, 3:6, P_SLICE] = -2.0 * np.einsum("kix,kxy->kiy", big_l, rot)
    dx = -np.linalg.solve(jx, f_p)  # (K, 6, 26): δP, ω
    rows = 6 if with_axes else 3
    jac = np.zeros((k_count, rows, N_PARAMETERS))
    jac[:, 0:3] = np.einsum("yx,kyp->kxp", rt, dx[:, 0:3])
    jac[:, 0:3, TRACKER_T_SLICE] = -rt.T[None]
    jac[:, 0:3, TRACKER_R_SLICE] = skew(m_pt)
    if with_axes:
        d_ws = -np.einsum("kxy,kyp->kxp", skew(w_static), dx[:, 3:6])
        jac[:, 3:6] = np.einsum("yx,kyp->kxp", rt, d_ws)
        dw_x, dw_y = lean_derivatives(_EZ, _EX, _EY, values[W_SLICE][:1], values[W_SLICE][1:])
        dw = np.stack([dw_x[0], dw_y[0]], axis=1)  # (3, 2) platform frame
        jac[:, 3:6, W_SLICE] = np.einsum("yx,kyz,zp->kxp", rt, rot, dw)
        jac[:, 3:6, TRACKER_R_SLICE] = skew(m_ax)
    return Prediction(m_pt, m_ax, jac.reshape(k_count * rows, N_PARAMETERS))


def _weighted(
    pred: Prediction, meas: Measurements, settings: CalibrationSettings
) -> tuple[FloatArray, FloatArray | None]:
    """The weighted residual vector (and Jacobian) of a prediction."""
    r_pt = (pred.points - meas.points) / settings.point_sigma
    if meas.axes is None:
        res = r_pt.reshape(-1)
        jac = None if pred.jacobian is None else pred.jacobian / settings.point_sigma
        return res, jac
    r_ax = (pred.axes - meas.axes) / settings.axis_sigma
    res = np.concatenate([r_pt, r_ax], axis=1).reshape(-1)
    if pred.jacobian is None:
        return res, None
    weights = np.array([settings.point_sigma] * 3 + [settings.axis_sigma] * 3)
    jac = pred.jacobian / np.tile(weights, meas.count)[:, None]
    return res, jac


def _apply(values: FloatArray, free: np.ndarray, step: FloatArray) -> FloatArray:
    """``values`` moved by ``step`` on the free parameters; the measuring frame's rotation turns
    by exp([δr]×) on the right (the Jacobian's perturbation)."""
    out = values.copy()
    full = np.zeros(N_PARAMETERS)
    full[free] = step
    out += full
    turn = full[TRACKER_R_SLICE]
    rot = rotation_exp(values[None, TRACKER_R_SLICE])[0] @ rotation_exp(turn[None])[0]
    out[TRACKER_R_SLICE] = rotation_vector(rot)
    return out


@dataclass(frozen=True)
class _Fit:
    values: FloatArray
    cost: float
    iterations: int
    jacobian: FloatArray
    residual: FloatArray


def _fit(
    head: Head,
    meas: Measurements,
    values: FloatArray,
    free: np.ndarray,
    settings: CalibrationSettings,
) -> _Fit:
    """Levenberg–Marquardt in the identifiable span of the free parameters (module docstring)."""
    with_axes = meas.axes is not None

    def evaluate(v: FloatArray, jac: bool) -> tuple[FloatArray, FloatArray | None]:
        return _weighted(predict(head, v, meas, jac, with_axes), meas, settings)

    res, jac = evaluate(values, True)
    assert jac is not None
    cost = float(res @ res)
    it = 0
    done = False
    while it < settings.max_iterations:
        it += 1
        sub = jac[:, free]
        norms = np.linalg.norm(sub, axis=0)
        seen = norms > 1e-300
        scaled = sub[:, seen] / norms[seen]
        u, s, vt = np.linalg.svd(scaled, full_matrices=False)
        keep = s >= settings.rank_ratio * s[0]
        g = u[:, keep].T @ res
        # Gauss–Newton in the identifiable span, halved until the cost falls (a line
        # search: along a long, curved valley damping would crawl).
        step_seen = -(vt[keep].T @ (g / s[keep])) / norms[seen]
        accepted = False
        for _ in range(40):
            step = np.zeros(int(free.sum()))
            step[seen] = step_seen
            trial = _apply(values, free, step)
            try:
                res_t, _ = evaluate(trial, False)
            except ConvergenceError:
                step_seen = 0.5 * step_seen
                continue
            cost_t = float(res_t @ res_t)
            if cost_t <= cost:
                accepted = True
                break
            step_seen = 0.5 * step_seen
        if not accepted:
            done = True  # no step lowers the cost: a minimum, to rounding
            break
        gain = cost - cost_t
        values = trial
        res, jac = evaluate(values, True)
        assert jac is not None
        cost = float(res @ res)
        if gain <= 1e-13 * cost + 1e-20 or float(np.abs(step_seen * norms[seen]).max()) < 1e-13:
            done = True
            break
    if not done:
        raise ConvergenceError(
            f"the calibration's least squares after {settings.max_iterations} steps (weighted "
            "residual shown; check the measurements' units and frame)",
            math.sqrt(cost / max(res.size, 1)) * settings.point_sigma,
            settings.point_sigma,
        )
    return _Fit(values, cost, it, jac, res)


def _kabsch(model: FloatArray, seen: FloatArray) -> Frame:
    """static_T_tracker that best maps the measured points ``seen`` onto ``model`` (both (K, 3)):
    the least-squares rigid fit (Kabsch)."""
    cm, cs = model.mean(axis=0), seen.mean(axis=0)
    h = (seen - cs).T @ (model - cm)
    u, _, vt = np.linalg.svd(h)
    d = np.sign(np.linalg.det(vt.T @ u.T))
    rot = vt.T @ np.diag([1.0, 1.0, d]) @ u.T
    return Frame(rot, cm - rot @ cs)


def _outliers(
    residual: FloatArray, used: np.ndarray, count: int, settings: CalibrationSettings
) -> np.ndarray:
    """Where a point residual (K,), m, lies beyond the χ²(3) quantile of probability
    1 − alpha/K against the robust scale of the residuals' components (module docstring)."""
    # With Gaussian noise σ per coordinate, |r|²/σ² is χ²(3): the median of |r| over the used
    # measurements estimates σ·√(χ²(3) median) and resists the outliers; a fit's residuals are
    # smaller than the noise by √(redundancy / rows), which the scale gives back.
    rows = 3.0 * float(used.sum())
    shrink = math.sqrt(rows / max(rows - N_PARAMETERS, 1.0))
    median = float(np.median(residual[used]))
    scale = median / math.sqrt(chi2.ppf(0.5, 3)) * shrink if median > 0.0 else settings.point_sigma
    threshold = math.sqrt(chi2.ppf(1.0 - settings.outlier_alpha / count, 3)) * scale
    return residual > threshold


def _point_residuals(head: Head, values: FloatArray, meas: Measurements) -> FloatArray:
    pred = predict(head, values, meas, False, False)
    return np.linalg.norm(pred.points - meas.points, axis=1)


def _combination(vector: FloatArray, names: list[str], reason: str) -> Combination:
    order = np.argsort(-np.abs(vector))
    terms = tuple((names[k], float(vector[k])) for k in order[:4] if abs(vector[k]) >= 0.1)
    return Combination(terms, reason)


def calibrate(
    head: Head | AsBuiltHead,
    meas: Measurements,
    settings: CalibrationSettings | None = None,
) -> CalibrationResult:
    """Identify the geometry of ``head`` (its drawing is the start) from measurements.

    Raises:
        InputError: too few measurements for the parameters the data can see.
        ConvergenceError: the forward kinematics fails at some readings (they are no pose of
            the head), or the fit does not converge.
    """
    settings = settings or CalibrationSettings()
    drawing = as_built(head).head if isinstance(head, AsBuiltHead) else head
    start_joints = as_built(drawing).joints
    if meas.count < 9:
        raise InputError(
            "measurements", meas.count, "are too few: a calibration needs at least 9 (40 or more)"
        )
    lim = drawing.limits
    slop = MAX_DEVIATION  # the most a leg's offset may be
    outside = (meas.readings < lim.q_min - slop) | (meas.readings > lim.q_max + slop)
    if outside.any():
        k, i = (int(x) for x in np.argwhere(outside)[0])
        raise InputError(
            f"measurement on line {meas.lines[k]}: rho{i + 1}",
            round(float(meas.readings[k, i]), 6),
            f"m is outside the stroke [{lim.q_min:g}, {lim.q_max:g}] m (±{slop:g} m for the "
            "offsets): check the units",
        )
    nominal = forward_pose(as_built(drawing), meas.readings)
    if not nominal.converged.all():
        k = int(np.flatnonzero(~nominal.converged)[0])
        raise InputError(
            f"measurement on line {meas.lines[k]}",
            [round(float(x), 6) for x in meas.readings[k]],
            "are leg readings (m) that no pose of the drawing's head has: check the units",
        )
    tracker0 = _kabsch(nominal.tool_point, meas.points)
    values0 = values_of(drawing, start_joints, tracker0)
    tracker_only = np.zeros(N_PARAMETERS, dtype=bool)
    tracker_only[TRACKER_T_SLICE] = tracker_only[TRACKER_R_SLICE] = True
    all_free = np.ones(N_PARAMETERS, dtype=bool)

    used = np.ones(meas.count, dtype=bool)
    limit = int(settings.max_outlier_share * meas.count)
    for _ in range(6):
        fit = _fit(drawing, meas.subset(used), values0, all_free, settings)
        residual = _point_residuals(drawing, fit.values, meas)
        new = used & _outliers(residual, used, meas.count, settings)
        if not new.any():
            break
        if int((~used).sum() + new.sum()) > limit:
            worst = np.argsort(-np.where(used, residual, -np.inf))[:3]
            lines = ", ".join(f"{meas.lines[k]} ({residual[k] * 1e6:.0f} um)" for k in worst)
            raise InputError(
                "measurements",
                int((~used).sum() + new.sum()),
                f"look like outliers, over {100 * settings.max_outlier_share:g} % of "
                f"{meas.count}: the data do not fit one head (the worst lines: {lines}); check "
                "the units, the columns' order and that one instrument frame holds throughout",
            )
        used &= ~new
    else:
        # Six rounds each set some aside: the last fit is of the set before the last round.
        fit = _fit(drawing, meas.subset(used), values0, all_free, settings)
        residual = _point_residuals(drawing, fit.values, meas)
    sub = meas.subset(used)
    before_fit = _fit(drawing, meas, values0, tracker_only, settings)
    residual_before = _point_residuals(drawing, before_fit.values, meas)
    residual_after = residual

    jac = fit.jacobian
    norms = np.linalg.norm(jac, axis=0)
    seen = norms > 1e-300
    _, s, vt = np.linalg.svd(jac[:, seen] / norms[seen], full_matrices=False)
    keep = s >= settings.rank_ratio * s[0]
    rank = int(keep.sum())
    redundancy = jac.shape[0] - rank
    if redundancy <= 0:
        raise InputError(
            "measurements", sub.count, f"leave no redundancy for {rank} identifiable directions"
        )
    variance = fit.cost / redundancy
    v_keep = vt[keep].T / s[keep]
    cov_seen = variance * (v_keep @ v_keep.T) / np.outer(norms[seen], norms[seen])
    sigma = np.full(N_PARAMETERS, np.nan)
    sigma[seen] = np.sqrt(np.diag(cov_seen))
    identified = seen.copy()
    names_seen = [n for n, ok in zip(PARAMETER_NAMES, seen, strict=True) if ok]
    fixed: list[Combination] = []
    for col in np.flatnonzero(~seen).tolist():
        fixed.append(
            Combination(
                ((PARAMETER_NAMES[col], 1.0),),
                "the measurements do not depend on it"
                + (" (measure the tool axis too)" if col in range(18, 20) else ""),
            )
        )
    for row in vt[~keep]:
        combo = _combination(row, names_seen, "moves no measurement; kept at the drawing's")
        fixed.append(combo)
        for name, _ in combo.terms:
            identified[PARAMETER_NAMES.index(name)] = False
    sigma = np.where(identified, sigma, np.nan)
    joints = joints_of(drawing, fit.values)
    name = drawing.name if drawing.name.endswith("(calibrated)") else f"{drawing.name} (calibrated)"
    named = dataclasses.replace(drawing, name=name) if len(name) <= 200 else drawing
    return CalibrationResult(
        head=AsBuiltHead(named, joints),
        static_T_tracker=tracker_of(fit.values),
        values=fit.values,
        sigma=sigma,
        identified=identified,
        fixed=tuple(fixed),
        weakest=_combination(
            vt[keep][-1],
            names_seen,
            f"the least well determined direction the data identify (condition number "
            f"{float(s[0] / s[keep][-1]):.3g})",
        ),
        singular_values=s,
        condition_number=float(s[0] / s[keep][-1]),
        rank=rank,
        variance_factor=float(variance),
        residual_before=residual_before,
        residual_after=residual_after,
        used=used,
        lines=meas.lines,
        iterations=fit.iterations,
    )
