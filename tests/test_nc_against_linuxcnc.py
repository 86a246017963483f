"""``powerhead nc``'s prediction against LinuxCNC running the same programs on the exported
machine (real, headless LinuxCNC; :mod:`tests.linuxcnc_machine`), under G61 (exact stops):
mm and inch, linear, rotary-only and mixed moves, inverse time (G93), rapids, arcs in the three
planes. Each program's duration is held to 1 % of LinuxCNC's, and the joints LinuxCNC
commands at every servo period to powerhead's joints at the same point of the path, 0.01 mm.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.spatial import cKDTree

from powerhead.app.nc_check import check_nc_file
from powerhead.limits.paths.nc_program import ProgramResult
from powerhead.robot.head import Head
from tests.linuxcnc_machine import Run, register, runs, unavailable

pytestmark = pytest.mark.skipif(unavailable() is not None, reason=str(unavailable()))

HEAD = Head()
BACK = "G0 X0 Y0 Z0 A0 B0"
PROGRAMS = {
    "linear_mm": [
        "G21 G90 G61",
        "G1 X20 Y10 Z-5 F600",
        "G1 X-5 Y-10 Z30 F1500",
        "G1 X0 Y0 Z0 F900",
    ],
    "linear_inch": ["G20 G90 G61", "G1 X0.8 Y0.4 F30", "G1 X-0.2 Z1 F45", "G1 X0 Y0 Z0 F20"],
    "rotary_inch": [
        "G20 G90 G61",
        "G1 A5 F60",
        "G1 A0 B10 F120",
        "G1 A10 B10 F300",
        "G1 A0 B0 F200",
    ],
    "mixed": [
        "G21 G90 G61",
        "G1 X10 Z-10 A10 B-5 F300",
        "G1 X-5 Z20 A-8 B6 F200",
        "G1 X0 Z0 A0 B0 F400",
    ],
    "inverse_time": ["G21 G90 G61 G93", "G1 X10 Y5 F6", "G1 A5 B5 F4", "G1 X0 Y0 A0 B0 F3", "G94"],
    "rapids": ["G21 G90 G61", "G0 X30 Z20", "G0 A15 B-10", "G0 X0 Z0 A0 B0"],
    "arcs": [
        "G21 G90 G61 F400",
        "G17 G1 X10 Y0",
        "G2 X-10 Y0 I-10 J0",
        "G18 G3 X10 Z0 I10 K0",
        "G19 G1 X0 Y0 Z0",
        "G2 Y10 Z0 J5 K0",
        "G1 Y0 F600",
    ],
}


def _text(lines: list[str]) -> str:
    return "\n".join([*lines, BACK, "M2", ""])


def _plan(files: dict[str, str]) -> tuple[list[str], dict[str, object]]:
    cmds = ["home"]
    for name, lines in PROGRAMS.items():
        files[f"{name}.ngc"] = _text(lines)
        cmds += [f"program {name}.ngc", "wait 0.3"]
    return cmds, {}


register("nc", HEAD, _plan)


@pytest.fixture(scope="module")
def recorded() -> Run:
    """The programs run on the exported machine (at once with the other machines' runs)."""
    return runs()["nc"][0]


@pytest.fixture(scope="module")
def predicted(tmp_path_factory: pytest.TempPathFactory) -> dict[str, ProgramResult]:
    tmp = tmp_path_factory.mktemp("nc")
    out = {}
    for name, lines in PROGRAMS.items():
        path = tmp / f"{name}.ngc"
        path.write_text(_text(lines))
        out[name] = check_nc_file(Path(path), HEAD, step_mm=0.2, step_deg=0.1)
    return out


def _bursts(run: Run) -> list[tuple[int, int]]:
    """Sample ranges [first, last] of motion, one per program (separated by rests)."""
    world = np.column_stack([run.column(a) for a in "XYZAB"])
    moving = np.flatnonzero(np.abs(np.diff(world, axis=0)).max(axis=1) > 0) + 1
    gaps = np.flatnonzero(np.diff(moving) > 200)  # 0.2 s at rest between programs
    starts = np.concatenate([[moving[0]], moving[gaps + 1]])
    ends = np.concatenate([moving[gaps], [moving[-1]]])
    return list(zip(starts.tolist(), ends.tolist(), strict=True))


def test_every_program_ran(recorded: Run) -> None:
    for r in recorded.results:
        assert r["ok"], r
    assert len(_bursts(recorded)) == len(PROGRAMS)


@pytest.mark.parametrize("name", list(PROGRAMS))
def test_duration_within_one_percent_under_g61(
    recorded: Run, predicted: dict[str, ProgramResult], name: str
) -> None:
    first, last = _bursts(recorded)[list(PROGRAMS).index(name)]
    measured = (last - first + 1) * recorded.period
    assert predicted[name].duration == pytest.approx(measured, rel=0.01), (
        predicted[name].duration,
        measured,
    )


@pytest.mark.parametrize("name", list(PROGRAMS))
def test_joints_at_the_same_path_point_within_10_um(
    recorded: Run, predicted: dict[str, ProgramResult], name: str
) -> None:
    first, last = _bursts(recorded)[list(PROGRAMS).index(name)]
    world = np.column_stack([recorded.column(a) for a in "XYZAB"])
    joints = np.column_stack([recorded.column(j) for j in ("tx", "ty", "q1", "q2", "q3")])
    nc = predicted[name]
    # The recorded joints trail the planned axes by 3 servo periods (the cubic interpolation).
    k = np.arange(first, last - 3)
    point, got = world[k], joints[k + 3]
    # The same path point: the foot on the chords next to the 6 nearest of powerhead's samples
    # (its samples are 0.2 mm and 0.1° apart; several, since the path comes back to its start).
    tree = cKDTree(nc.samples.world)
    _, nearest = tree.query(point, k=6)
    best = np.full(len(k), np.inf)
    want = np.empty_like(got)
    for lo in [*(nearest.T - 1), *nearest.T]:
        lo = np.clip(lo, 0, len(nc.samples.world) - 2)
        a, b = nc.samples.world[lo], nc.samples.world[lo + 1]
        ab = b - a
        t = np.clip(
            np.sum((point - a) * ab, axis=1) / np.maximum(np.sum(ab * ab, axis=1), 1e-30), 0, 1
        )
        foot = a + t[:, None] * ab
        dist = np.linalg.norm(point - foot, axis=1)
        interp = nc.joints[lo] + t[:, None] * (nc.joints[lo + 1] - nc.joints[lo])
        better = dist < best
        best = np.where(better, dist, best)
        want[better] = interp[better]
    # On powerhead's path: to the recording's 6 decimals, and on arcs the chords' sag (1 µm
    # for 0.2 mm steps on a 5 mm radius).
    assert best.max() < 2e-3
    assert np.abs(got - want).max() <= 0.01
