"""The figure of an NC program over time (matplotlib's Agg canvas, one axis per unit).

This module draws on a bare :class:`matplotlib.figure.Figure` with the Agg canvas, without
pyplot or the 3-D toolkit, so that ``powerhead nc --out`` imports about half of matplotlib.
It draws :class:`~powerhead.app.reports.nc_figure_data.NcFigureData`: a long curve as its
envelope, the band between each bin's smallest and largest value, edged by a line one pixel
wide, which is far less for the rasteriser than a zigzag through every sample.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from powerhead._atomic import atomic_path
from powerhead.app.reports.nc_figure_data import Curve, NcFigureData

#: The figure's resolution, dots per inch (as the other figures).
DPI = 110


def _curve(ax: Any, c: Curve, **style: Any) -> None:
    """A curve: its samples as a line, or its envelope as an edged band."""
    if not c.band:
        ax.plot(c.t, c.low, lw=1, **style)
        return
    (line,) = ax.plot(c.t, 0.5 * (c.low + c.high), lw=1, **style)
    color = line.get_color()
    ax.fill_between(c.t, c.low, c.high, color=color, lw=1, edgecolor=color)


def plot_nc_program(data: NcFigureData, path: Path) -> None:
    """An NC program over time (s), one axis per unit: the legs (mm), their speeds (mm/s) and
    accelerations (mm/s²) against the limits, the smallest length margin (mm) and the
    smallest angle margin (deg), with the source lines where they change; written to
    ``path`` as PNG (atomically)."""
    fig = Figure(figsize=(8, 11))
    FigureCanvasAgg(fig)
    axes = fig.subplots(5, 1, sharex=True)
    ax_q, ax_v, ax_a, ax_len, ax_ang = axes
    for i in range(3):
        _curve(ax_q, data.legs[i], label=f"q{i + 1}")
        _curve(ax_v, data.speeds[i], label=f"dq{i + 1}/dt")
        _curve(ax_a, data.accels[i], label=f"d²q{i + 1}/dt²")
    ax_q.set_ylabel("leg length [mm]")
    for ax, limit, unit in ((ax_v, data.speed_max, "mm/s"), (ax_a, data.accel_max, "mm/s²")):
        for sign in (1.0, -1.0):
            ax.axhline(sign * limit, color="tab:red", lw=1, ls="--")
        ax.set_ylabel(f"leg {'speed' if ax is ax_v else 'accel.'} [{unit}]")
    for ax, margin, outside, unit in (
        (ax_len, data.length_margin, data.length_outside, "mm"),
        (ax_ang, data.angle_margin, data.angle_outside, "deg"),
    ):
        _curve(ax, margin, color="tab:blue")
        ax.axhline(0.0, color="tab:red", lw=1)
        if outside[0].size:
            ax.scatter(*outside, s=6, color="tab:red", label="outside")
        ax.set_ylabel(f"{'length' if unit == 'mm' else 'angle'} margin [{unit}]")
    for ax in axes:
        ax.grid(alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7, loc="upper right")
    ax_ang.set_xlabel("time [s]")
    for t, line in zip(*data.marks, strict=True):
        ax_ang.annotate(f"line {int(line)}", (t, 0.0), fontsize=6, rotation=90, alpha=0.7)
    fig.suptitle("NC program: legs, their speed and acceleration, the smallest margins")
    fig.subplots_adjust(left=0.12, right=0.97, top=0.95, bottom=0.05, hspace=0.12)
    fig.align_ylabels(axes)
    with atomic_path(path, suffix=".png") as tmp:
        fig.savefig(tmp, format="png", dpi=DPI)
