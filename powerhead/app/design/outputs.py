"""What a sweep leaves besides its results file: the Pareto front, plots, a summary, and the best
designs as head files ready for ``powerhead report --head``."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np

from powerhead._atomic import write_text_atomic
from powerhead.app.design.metrics import design_head
from powerhead.app.design.spec import METRICS, DesignSpec
from powerhead.app.design.sweep import pareto_rows
from powerhead.app.files.table_io import write_columns
from powerhead.app.reports.plots import save
from powerhead.robot import head_file

#: How many of the front's designs are written as head files.
BEST = 3


def _column(rows: list[dict[str, Any]], key: str) -> np.ndarray:
    return np.array(
        [float(r.get(key, math.nan)) if r.get(key, "") != "" else math.nan for r in rows]
    )


def write_outputs(spec: DesignSpec, rows: list[dict[str, Any]], out: Path) -> dict[str, Any]:
    """pareto.csv, objectives.png, parameters.png, summary.md and best/*.toml into ``out``."""
    unique = list({r["id"]: r for r in rows}.values())
    ok = [r for r in unique if r.get("status") == "ok"]
    front = pareto_rows(spec, unique)
    cols = ["id", *spec.parameters, *spec.objectives]
    write_columns(out / "pareto.csv", {c: [r.get(c, "") for r in front] for c in cols})
    front_ids = {r["id"] for r in front}
    _plot_objectives(spec, ok, front_ids, out / "objectives.png")
    _plot_parameters(spec, ok, front_ids, out / "parameters.png")
    best_dir = out / "best"
    best_dir.mkdir(parents=True, exist_ok=True)
    first = spec.objectives[0]
    sign = -1.0 if first in spec.maximize else 1.0
    ranked = sorted(front, key=lambda r: sign * float(r[first]))[:BEST]
    base_toml = head_file.dumps(spec.base)
    written = []
    for r in ranked:
        head = design_head(
            base_toml, {k: float(r[k]) for k in spec.parameters}, f"design-{r['id']}"
        )
        path = best_dir / f"design_{r['id']}.toml"
        head_file.save(head, path)
        written.append(path.name)
    base = unique[0] if unique else {}
    write_text_atomic(out / "summary.md", _summary(spec, unique, ok, front, ranked, base))
    return {"designs": len(unique), "ok": len(ok), "front": len(front), "best": written}


def _plot_objectives(
    spec: DesignSpec, ok: list[dict[str, Any]], front: set[str], path: Path
) -> None:
    names = list(spec.objectives)
    k = max(1, len(names) - 1)
    fig, axes = plt.subplots(k, k, figsize=(4.2 * k, 3.8 * k), squeeze=False)
    mask = np.array([r["id"] in front for r in ok], dtype=bool)
    for i in range(k):
        for j in range(k):
            ax = axes[i, j]
            if len(names) == 1:
                y = _column(ok, names[0])
                ax.plot(np.arange(len(ok)), y, "o", ms=3, color="0.6")
                ax.plot(
                    np.flatnonzero(mask), y[mask], "o", ms=5, color="tab:red", label="Pareto front"
                )
                ax.set_xlabel("design")
                ax.set_ylabel(names[0])
                continue
            if j > i:
                ax.axis("off")
                continue
            x, y = _column(ok, names[j]), _column(ok, names[i + 1])
            ax.plot(x, y, "o", ms=3, color="0.6", label="designs")
            ax.plot(x[mask], y[mask], "o", ms=5, color="tab:red", label="Pareto front")
            if ok:
                ax.plot(x[:1], y[:1], "*", ms=12, color="k", label="base head")
            ax.set_xlabel(names[j], fontsize=8)
            ax.set_ylabel(names[i + 1], fontsize=8)
            ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=7)
    fig.suptitle("Objectives pairwise, the Pareto front highlighted")
    save(fig, path)


def _plot_parameters(
    spec: DesignSpec, ok: list[dict[str, Any]], front: set[str], path: Path
) -> None:
    params, objs = list(spec.parameters), list(spec.objectives)
    fig, axes = plt.subplots(
        len(objs), len(params), figsize=(3.4 * len(params), 3.0 * len(objs)), squeeze=False
    )
    mask = np.array([r["id"] in front for r in ok], dtype=bool)
    for i, o in enumerate(objs):
        for j, p in enumerate(params):
            ax = axes[i, j]
            x, y = _column(ok, p), _column(ok, o)
            ax.plot(x, y, "o", ms=3, color="0.6")
            ax.plot(x[mask], y[mask], "o", ms=4, color="tab:red")
            ax.set_xlabel(p, fontsize=8)
            ax.set_ylabel(o, fontsize=8)
            ax.grid(alpha=0.3)
    fig.suptitle("Each parameter against each objective (red: Pareto front)")
    save(fig, path)


def _summary(
    spec: DesignSpec, unique: list[dict[str, Any]], ok: list[dict[str, Any]],
    front: list[dict[str, Any]], ranked: list[dict[str, Any]], base: dict[str, Any],
) -> str:  # fmt: skip
    lines = [
        "# powerhead design sweep",
        "",
        f"{len(unique)} designs ({spec.method}), {len(ok)} evaluated, "
        f"{len(unique) - len(ok)} could not be (their reasons are in results.csv); "
        f"{len(front)} on the Pareto front of "
        + ", ".join(f"{'max' if o in spec.maximize else 'min'} {o}" for o in spec.objectives)
        + ".",
        "",
        "## The best designs beside the base head",
        "",
        "| design | " + " | ".join([*spec.parameters, *spec.objectives]) + " |",
        "|---" * (1 + len(spec.parameters) + len(spec.objectives)) + "|",
    ]

    def cells(r: dict[str, Any]) -> str:
        return " | ".join(
            f"{float(r[k]):.4g}" if r.get(k, "") != "" else ""
            for k in [*spec.parameters, *spec.objectives]
        )

    if base:
        lines.append(f"| base head {spec.base.name!r} | {cells(base)} |")
    for r in ranked:
        lines.append(f"| {r['id']} (best/design_{r['id']}.toml) | {cells(r)} |")
    lines += ["", "Metrics: " + "; ".join(f"{k}: {METRICS[k]}" for k in spec.objectives), ""]
    return "\n".join(lines)
