"""The certified check of a head as built: the readings' space cut into cubes, each proven.

The drawing's certified check is a closed form proven over cells of poses; a head as built has
no closed forms (its parasitic motions are solved by Newton), so its certificate is the proof
itself. The readings' box (each leg's stroke as its reading, :func:`reading_box`) is cut into
``n0``³ cubes; :func:`~powerhead.limits.certificate.as_built_cell_kernel.ab_cell` decides each
(proven inside, proven outside, or open, by a Krawczyk enclosure of the pose and bounds of every
margin over it: the argument is in that module's docstring), and an open cube is cut into its
eight halves, down to ``levels`` halvings; then the open cubes whose centre is inside are halved
once more (most of the open cubes' inside volume is there). What is still open is rejected.
The check accepts a reading exactly when it lies in a cube proven inside.

So every reading the check accepts has a pose of the head as built, the one the exact check
solves at the cube's centre continued over the cube, that meets every limit (whether the exact
check's Newton reaches that pose from its start is tested, not proven: see the cell test), and
its false rejects are the open cubes of the last level (a band of about one cube along the
boundary) and what the enclosure cannot reach. Stored: the cubes proven inside, per level, as
sorted keys i + n·(j + n·k) (n = n0·2^level); a reading's cube at each level is found by
``searchsorted``, on every reading at once.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
from numpy.typing import NDArray

from powerhead.limits.checks.as_built_certified_check import AsBuiltCertificate
from powerhead.limits.checks.box import OperatingBox
from powerhead.robot.as_built import AsBuiltHead
from powerhead.types import FloatArray

#: Cubes per axis at level 0, and the halvings after it: the last full level's cube is the
#: stroke / (n0·2^levels), 0.515 m / 512 ≈ 1 mm on the paper's head, and 0.5 mm after the
#: last halving of the open cubes with an inside centre.
N0 = 8
LEVELS = 6
#: A cube whose centre has no pose (the exact check's FK fails there) is rejected without
#: more splitting once its half-width is this small (m): the Table 1 limits lie far inside the
#: readings where the head assembles in its working mode.
NO_POSE_HALF = 2.5e-3
#: Cubes decided per call of the kernel (memory: about 100 bytes each).
CHUNK = 1 << 19
#: The cube's half-width the proof speaks of is this much wider than the cube (relative and
#: m), so that a reading on a face, or rounded into a cube by the lookup, is inside it.
_WIDEN_REL, _WIDEN_ABS = 1e-9, 1e-12


def reading_box(asb: AsBuiltHead) -> tuple[FloatArray, float]:
    """(lo (3,), edge) of the readings' box: each leg's reading from q_min − offset_i, the
    stroke q_max − q_min wide, m."""
    lim = asb.head.limits
    off = np.asarray(asb.joints.arrays()[3], dtype=float)
    return lim.q_min - off, float(lim.q_max - lim.q_min)


def scale_length(asb: AsBuiltHead) -> float:
    """The length (m) that scales the platform's rotation in the enclosure: the largest
    distance of a spherical joint from the joints' centre."""
    _, _, a, _, _, _ = asb.joints.arrays()
    return float(np.max(np.linalg.norm(a - a.mean(axis=0)[None, :], axis=1)))


def prove_as_built(
    asb: AsBuiltHead,
    box: OperatingBox | None = None,
    n0: int = N0,
    levels: int = LEVELS,
    progress: Any = None,
    finish: bool = True,
    max_seconds: float | None = None,
    max_memory_mb: float | None = None,
) -> AsBuiltCertificate:
    """The certificate of ``asb`` over ``box`` (default: the whole Table 1 workspace): ``n0``³
    cubes, halved ``levels`` times where open, and with ``finish`` once more where open with an
    inside centre (there most of the inside volume of the open cubes lies; the others are
    rejected); ``progress`` (a callable of the level, the cubes decided so far and the open
    fraction) is told after each level.

    Raises:
        ProofStopped: the proof ran past ``max_seconds`` (s of wall time).
        MemoryStopped: its resident memory passed ``max_memory_mb`` (MB).
    """
    from powerhead.exceptions import MemoryStopped, ProofStopped
    from powerhead.limits.certificate.as_built_cell_kernel import (
        INSIDE,
        N_DIAG,
        NO_POSE,
        OPEN,
        OUTSIDE,
        ab_cells,
    )
    from powerhead.limits.checks.as_built_kernel import as_built_params
    from powerhead.limits.checks.exact_check import WORKING_MODE_THETA_MAX
    from powerhead.resident import resident_mb

    start = time.perf_counter()
    box = box or OperatingBox()
    p = as_built_params(asb, box, float(WORKING_MODE_THETA_MAX))
    c = scale_length(asb)
    lo, size = reading_box(asb)
    g = np.arange(n0)
    idx = np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3).astype(np.int32)
    inside: list[NDArray[np.int64]] = []
    cells: list[int] = []
    open_volume = 1.0
    given_up = 0.0  # the open cubes of the last full level left unsplit, as volume
    for level in range(levels + 2):
        n = n0 << level
        edge = size / n
        half = 0.5 * edge * (1.0 + _WIDEN_REL) + _WIDEN_ABS
        codes = np.empty(idx.shape[0], dtype=np.int8)
        centre_inside = np.empty(idx.shape[0], dtype=bool)
        for a in range(0, idx.shape[0], CHUNK):
            part = idx[a : a + CHUNK]
            centre = np.ascontiguousarray(lo[None, :] + (part + 0.5) * edge)
            diag = np.empty((part.shape[0], N_DIAG))
            out = np.empty(part.shape[0], dtype=np.int8)
            ab_cells(p, c, centre, half, out, diag)
            elapsed = time.perf_counter() - start
            if max_seconds is not None and elapsed > max_seconds:
                raise ProofStopped(
                    f"head {asb.name!r} as built: its certificate's proof ran past "
                    f"--max-seconds {max_seconds:g} at level {level} of {levels + 1} (more time "
                    "proves it: the time is no property of the head)"
                )
            rss = resident_mb()
            if max_memory_mb is not None and rss is not None and rss > max_memory_mb:
                raise MemoryStopped(
                    f"head {asb.name!r} as built: its certificate's proof passed --max-memory "
                    f"{max_memory_mb:g} ({rss:.0f} MB resident at level {level}; fewer "
                    "--as-built-levels need less)"
                )
            if half <= NO_POSE_HALF:
                out[(out == OPEN) & (diag[:, 1] == NO_POSE)] = OUTSIDE
            codes[a : a + CHUNK] = out
            centre_inside[a : a + CHUNK] = diag[:, 3] >= 0.0
        accepted = idx[codes == INSIDE].astype(np.int64)
        inside.append(np.sort(accepted[:, 0] + n * (accepted[:, 1] + n * accepted[:, 2])))
        cells.append(int(idx.shape[0]))
        is_open = codes == OPEN
        still = idx[is_open]
        open_volume = given_up + still.shape[0] / float(n) ** 3
        if progress is not None:
            progress(level, sum(cells), open_volume)
        if level == levels + 1 or (level == levels and not finish) or still.shape[0] == 0:
            break
        if level == levels:
            keep = centre_inside[is_open]
            given_up = float((~keep).sum()) / float(n) ** 3
            still = still[keep]
        d = np.array([[i, j, k] for i in (0, 1) for j in (0, 1) for k in (0, 1)], dtype=np.int32)
        idx = (2 * still[:, None, :] + d[None, :, :]).reshape(-1, 3)
    return AsBuiltCertificate(
        lo=lo,
        size=size,
        n0=n0,
        inside=tuple(inside),
        cells=tuple(cells),
        open_fraction=open_volume,
        seconds=time.perf_counter() - start,
    )
