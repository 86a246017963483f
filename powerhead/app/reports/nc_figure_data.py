"""What the NC program's figure draws, reduced from the samples by numpy (no matplotlib).

``powerhead nc --out`` draws its figure in a child process (:mod:`~powerhead.app.files.beside`).
The samples of a 10⁵-line program are 3·10⁵ rows, about 38 MB to hand over. Past
4·ENVELOPE_BINS samples a curve is drawn as its envelope anyway: the band between the smallest
and the largest value in each of ENVELOPE_BINS stretches of time, which is what a screen's
pixels show of the curve (a bin is narrower than a pixel of the axes). So this process reduces
each curve to that band and hands over about 0.5 MB; :mod:`~powerhead.app.reports.nc_plot`
draws it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Stretches of time of a drawn envelope: more than the axes' width in pixels (about 750).
ENVELOPE_BINS = 1000
#: The most source lines named along the time axis.
LINE_MARKS = 20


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


@dataclass(frozen=True)
class Curve:
    """A curve to draw: its samples (``band`` False: ``low`` is ``high``, the values) or its
    envelope (``band`` True: each bin's smallest and largest value), over ``t`` (s)."""

    t: np.ndarray
    low: np.ndarray
    high: np.ndarray
    band: bool


def curve(t: np.ndarray, y: np.ndarray) -> Curve:
    """The :class:`Curve` of the values ``y`` over ``t``: their envelope past 4·ENVELOPE_BINS
    samples, else the samples."""
    reduced = envelope(t, y)
    if reduced is None:
        return Curve(t, y, y, False)
    return Curve(*reduced, True)


@dataclass(frozen=True)
class NcFigureData:
    """The NC program's figure, ready to draw.

    Attributes:
        legs, speeds, accels: per leg, its length (mm), speed (mm/s), acceleration (mm/s²).
        speed_max, accel_max: the legs' limits, mm/s and mm/s².
        length_margin, angle_margin: the smallest length margin (mm) and angle margin (deg),
            NaN where not finite.
        length_outside, angle_outside: (t s, margin) of samples outside (at most about
            4·ENVELOPE_BINS of them, spread over all), NaN margins drawn at 0.
        marks: (t s, source line) where the source line changes, at most about LINE_MARKS.
    """

    legs: tuple[Curve, Curve, Curve]
    speeds: tuple[Curve, Curve, Curve]
    accels: tuple[Curve, Curve, Curve]
    speed_max: float
    accel_max: float
    length_margin: Curve
    angle_margin: Curve
    length_outside: tuple[np.ndarray, np.ndarray]
    angle_outside: tuple[np.ndarray, np.ndarray]
    marks: tuple[np.ndarray, np.ndarray]


def _outside(t: np.ndarray, values: np.ndarray, shown: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(t, margin) of the samples whose margin ``values`` is not ≥ 0 (NaN included), thinned to
    about 4·ENVELOPE_BINS: where they are, not how many."""
    bad = np.flatnonzero(~(values >= 0))
    bad = bad[:: max(1, bad.size // (4 * ENVELOPE_BINS))]
    return t[bad], np.nan_to_num(shown[bad], nan=0.0)


def _per_leg(t: np.ndarray, columns: np.ndarray) -> tuple[Curve, Curve, Curve]:
    """The curves of the three legs' columns (N, 3) over ``t``."""
    return curve(t, columns[:, 0]), curve(t, columns[:, 1]), curve(t, columns[:, 2])


def nc_figure_data(
    t: np.ndarray,
    line: np.ndarray,
    joints: np.ndarray,
    leg_speed: np.ndarray,
    leg_accel: np.ndarray,
    speed_max: float,
    accel_max: float,
    length_margin: np.ndarray,
    angle_margin: np.ndarray,
) -> NcFigureData:
    """The figure of samples at times ``t`` (s) on source lines ``line``: the legs (mm,
    ``joints``' columns 2-4 of tx, ty, q1, q2, q3 in mm), their speeds and accelerations (m/s,
    m/s²) against the limits (m/s, m/s²), the smallest length margin (m) and angle margin
    (rad)."""
    length = 1e3 * length_margin
    angle = np.degrees(angle_margin)
    length_shown = np.where(np.isfinite(length), length, np.nan)
    angle_shown = np.where(np.isfinite(angle), angle, np.nan)
    starts = np.flatnonzero(np.concatenate([[True], line[1:] != line[:-1]]))
    marks = starts[:: max(1, len(starts) // LINE_MARKS)]
    return NcFigureData(
        legs=_per_leg(t, joints[:, 2:5]),
        speeds=_per_leg(t, 1e3 * leg_speed),
        accels=_per_leg(t, 1e3 * leg_accel),
        speed_max=1e3 * speed_max,
        accel_max=1e3 * accel_max,
        length_margin=curve(t, length_shown),
        angle_margin=curve(t, angle_shown),
        length_outside=_outside(t, length, length_shown),
        angle_outside=_outside(t, angle, angle_shown),
        marks=(t[marks], line[marks]),
    )
