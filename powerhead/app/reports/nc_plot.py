"""The figure of an NC program over time (matplotlib's Agg canvas, one axis per unit).

This module draws on a bare :class:`matplotlib.figure.Figure` with the Agg canvas, without
pyplot or the 3-D toolkit, so that ``powerhead nc --out`` imports about half of matplotlib.
Past 4·ENVELOPE_BINS samples a curve is drawn as its envelope: the band between the smallest
and the largest value in each of ENVELOPE_BINS stretches of time, edged by a line one pixel
wide, which is what a screen's pixels show of the curve anyway (a bin is narrower than a pixel
of the axes), and far less for the rasteriser than a zigzag through every bin.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from powerhead._atomic import atomic_path

#: Stretches of time of a drawn envelope: more than the axes' width in pixels (about 750).
ENVELOPE_BINS = 1000
#: The figure's resolution, dots per inch (as the other figures).
DPI = 110


def envelope(t: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """(t, low, high) of each bin's first time, smallest and largest value (NaN ignored; a bin
    of NaN stays NaN) past 4·ENVELOPE_BINS samples; None for fewer (drawn as they are)."""
    n = len(t)
    if n <= 4 * ENVELOPE_BINS:
        return None
    starts = np.linspace(0, n, ENVELOPE_BINS, endpoint=False).astype(np.intp)
    with np.errstate(invalid="ignore"):
        low = np.fmin.reduceat(y, starts)
        high = np.fmax.reduceat(y, starts)
    ends = np.append(t[starts[1:]], t[-1])
    # each bin spans its time: its value at its start and at its end
    return (
        np.column_stack([t[starts], ends]).ravel(),
        np.repeat(low, 2),
        np.repeat(high, 2),
    )


def _curve(ax: Any, t: np.ndarray, y: np.ndarray, **style: Any) -> None:
    """``y`` over ``t``: the samples as a line, or their envelope as an edged band."""
    band = envelope(t, y)
    if band is None:
        ax.plot(t, y, lw=1, **style)
        return
    tb, low, high = band
    (line,) = ax.plot(tb, 0.5 * (low + high), lw=1, **style)
    color = line.get_color()
    ax.fill_between(tb, low, high, color=color, lw=1, edgecolor=color)


def plot_nc_program(
    t: np.ndarray,
    line: np.ndarray,
    joints: np.ndarray,
    leg_speed: np.ndarray,
    leg_accel: np.ndarray,
    speed_max: float,
    accel_max: float,
    length_margin: np.ndarray,
    angle_margin: np.ndarray,
    path: Path,
) -> None:
    """An NC program over time (s), one axis per unit: the legs (mm, ``joints``' columns 2-4,
    which are tx, ty, q1, q2, q3 in mm), their speeds (mm/s) and accelerations (mm/s², from m/s and m/s²) against the
    limits (m/s, m/s²), the smallest length margin (mm, from m) and the smallest angle margin
    (deg, from rad), with the source lines where they change; written to ``path`` as PNG
    (atomically)."""
    fig = Figure(figsize=(8, 11))
    FigureCanvasAgg(fig)
    axes = fig.subplots(5, 1, sharex=True)
    ax_q, ax_v, ax_a, ax_len, ax_ang = axes
    for i in range(3):
        _curve(ax_q, t, joints[:, 2 + i], label=f"q{i + 1}")
        _curve(ax_v, t, 1e3 * leg_speed[:, i], label=f"dq{i + 1}/dt")
        _curve(ax_a, t, 1e3 * leg_accel[:, i], label=f"d²q{i + 1}/dt²")
    ax_q.set_ylabel("leg length [mm]")
    for ax, limit, unit in ((ax_v, speed_max, "mm/s"), (ax_a, accel_max, "mm/s²")):
        for sign in (1.0, -1.0):
            ax.axhline(sign * 1e3 * limit, color="tab:red", lw=1, ls="--")
        ax.set_ylabel(f"leg {'speed' if ax is ax_v else 'accel.'} [{unit}]")
    for ax, values, unit in ((ax_len, 1e3 * length_margin, "mm"),
                             (ax_ang, np.degrees(angle_margin), "deg")):  # fmt: skip
        m = np.where(np.isfinite(values), values, np.nan)
        _curve(ax, t, m, color="tab:blue")
        ax.axhline(0.0, color="tab:red", lw=1)
        bad = np.flatnonzero(~(values >= 0))
        if bad.size:
            bad = bad[:: max(1, bad.size // (4 * ENVELOPE_BINS))]  # where, not how many
            ax.scatter(
                t[bad], np.nan_to_num(m[bad], nan=0.0), s=6, color="tab:red", label="outside"
            )
        ax.set_ylabel(f"{'length' if unit == 'mm' else 'angle'} margin [{unit}]")
    for ax in axes:
        ax.grid(alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7, loc="upper right")
    ax_ang.set_xlabel("time [s]")
    starts = np.flatnonzero(np.concatenate([[True], line[1:] != line[:-1]]))
    for k in starts[:: max(1, len(starts) // 20)]:
        ax_ang.annotate(f"line {int(line[k])}", (t[k], 0.0), fontsize=6, rotation=90, alpha=0.7)
    fig.suptitle("NC program: legs, their speed and acceleration, the smallest margins")
    fig.subplots_adjust(left=0.12, right=0.97, top=0.95, bottom=0.05, hspace=0.12)
    fig.align_ylabels(axes)
    with atomic_path(path, suffix=".png") as tmp:
        fig.savefig(tmp, format="png", dpi=DPI)
