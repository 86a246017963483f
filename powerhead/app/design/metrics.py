"""The metrics of one design: a head made from the base head and the design's parameters.

Each runs on a Dask worker as a plain function of plain values (the base head as TOML text), so
that any cluster can run it. A design that cannot be evaluated (an invalid head, an empty
workspace, no certified check) comes back as a row with its reason, never as an exception.
"""

from __future__ import annotations

import hashlib
import json
import math
import time
import tomllib
from typing import Any

import numpy as np

from powerhead.exceptions import SetupError, UserInputError
from powerhead.robot import head_file
from powerhead.robot.head import Head


def design_id(params: dict[str, float]) -> str:
    """A stable id of a design: a hash of its parameters (sorted, exact repr)."""
    text = json.dumps({k: repr(float(v)) for k, v in sorted(params.items())})
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:12]


def design_head(base_toml: str, params: dict[str, float], name: str) -> Head:
    """The base head with ``params`` (head-file keys: "a", "limits.q_max", ...) replaced."""
    doc = tomllib.loads(base_toml)
    for key, value in params.items():
        if key.startswith("limits."):
            field = key.split(".", 1)[1]
            limits = doc["limits"]
            if field.endswith("_deg"):
                limits.pop(field[:-4] + "_rad", None)
            limits[field] = float(value)
        else:
            doc["geometry"][key] = float(value)
    doc["name"] = name
    return head_file.head_from_mapping(doc)


def warm() -> None:
    """Compile (or load from numba's cache) the kernels a design uses, once per worker."""
    from powerhead.limits.checks.exact_check import ExactCheck
    from powerhead.limits.checks.paper_check import PaperCheck
    from powerhead.limits.checks.thresholds import PAPER_THRESHOLDS

    q = np.array([[0.6269, 0.8121, 0.8123]])
    ExactCheck(Head()).inside(q)
    PaperCheck(PAPER_THRESHOLDS).inside(q)


def evaluate_design(settings: dict[str, Any], params: dict[str, float]) -> dict[str, Any]:
    """Every metric of one design (see powerhead.app.design.spec.METRICS) as a row."""
    start = time.perf_counter()
    ident = design_id(params)
    row: dict[str, Any] = {"id": ident, **params, "status": "ok", "reason": ""}
    try:
        head = design_head(settings["base_toml"], params, f"design-{ident}")
        row.update(head_metrics(head, settings))
    except (UserInputError, SetupError) as exc:  # a defect (InternalError) is no design's
        row["status"], row["reason"] = "failed", str(exc)
    row["seconds"] = time.perf_counter() - start
    return row


def head_metrics(head: Head, settings: dict[str, Any]) -> dict[str, float]:
    """The metrics of a valid head; PowerheadError when it has no workspace."""
    from powerhead.constraints.margins import constraint_margins
    from powerhead.exceptions import InputError
    from powerhead.kinematics.inverse import leg_lengths
    from powerhead.kinematics.leg_model import leg_lengths_and_jacobian
    from powerhead.limits.checks.exact_check import ExactCheck
    from powerhead.limits.checks.paper_check import PaperCheck
    from powerhead.workspace.boundary_search import compute_workspace, dexterous_volume

    ws = compute_workspace(head, settings["resolution"])
    if not ws.volume_tool > 0.0:
        raise InputError("workspace", 0.0, "is empty: no pose of this head meets every limit")
    z_lo, z_hi = settings["z_range"]
    in_range = (ws.z >= z_lo) & (ws.z <= z_hi)
    dex = np.where(np.isfinite(ws.dexterous_theta_max), ws.dexterous_theta_max, 0.0)
    dex = np.where(ws.dexterous_theta_min > 0.0, 0.0, dex)  # a hole at θ = 0: no guaranteed tilt
    out = {
        "reachable_volume_l": 1e3 * ws.volume_tool,
        "dexterous_volume_l": 1e3 * dexterous_volume(ws),
        "dexterous_theta_max_deg": math.degrees(float(dex[in_range].min()))
        if in_range.any()
        else 0.0,
    }
    # Random poses around the head's own workspace: z over its slices, θ to 55°.
    rng = np.random.default_rng(0)
    n = int(settings["samples"])
    z = rng.uniform(float(ws.z[0]), float(ws.z[-1]), n)
    theta = np.radians(rng.uniform(0.0, 55.0, n))
    psi = rng.uniform(0.0, 2.0 * np.pi, n)
    m = constraint_margins(head, z, theta, psi)
    feasible = m.feasible()
    delta = m.values[18:21].min(axis=0)
    out["min_delta_margin_mm"] = 1e3 * float(delta[feasible].min()) if feasible.any() else math.nan
    # The Jacobian over the dexterous workspace: feasible poses within each height's
    # all-ψ range of θ.
    dex_hi = np.interp(
        z, ws.z, np.where(np.isfinite(ws.dexterous_theta_max), ws.dexterous_theta_max, -1.0)
    )
    dex_lo = np.interp(
        z, ws.z, np.where(np.isfinite(ws.dexterous_theta_min), ws.dexterous_theta_min, np.inf)
    )
    inner = feasible & (theta >= dex_lo) & (theta <= dex_hi)
    u, v = np.sin(theta) * np.cos(psi), np.sin(theta) * np.sin(psi)
    _, jac = leg_lengths_and_jacobian(head, z[inner], u[inner], v[inner])
    jac = np.moveaxis(jac, -1, 0).copy()  # (N, 3, 3): dq_i / d(z, u, v)
    jac[:, :, 1:] /= head.a  # per a·u, a·v: dimensionless columns
    out["jacobian_condition"] = float(np.linalg.cond(jac).max()) if len(jac) else math.nan
    q = leg_lengths(head, z, theta, psi)
    truth = ExactCheck(head).inside(q)
    paper = PaperCheck.for_head(head).inside(q)
    out["paper_false_accept_rate"] = float((paper & ~truth).mean())
    if settings.get("certified"):
        from powerhead.limits.stores.check_store import certified_check_for

        certified = certified_check_for(head).inside(q)
        out["certified_false_reject_rate"] = float((~certified & truth).sum() / max(1, truth.sum()))
    return out
