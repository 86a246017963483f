"""``powerhead nc``'s prediction against LinuxCNC running the same programs on the exported
machine (real, headless LinuxCNC; :mod:`tests.linuxcnc_machine`).

Under G61 (exact stops): mm and inch, linear, rotary-only and mixed moves, inverse time (G93),
feed per revolution (G95), rapids, arcs in the three planes; each program's duration is held to 1 % of LinuxCNC's. Under
G64 and G64 P (blended corners): blend arcs in and out of the axis planes, tangent joins, a
zig-zag of short moves, parabolic blends of rotary and mixed moves, a reversal, a dwell, inch;
each duration is held to 3 %. In both, the joints LinuxCNC commands at every servo period are
held to powerhead's joints at the same point of the path: 0.01 mm (less than every blend
tolerance P used), 0.02 mm on the parabolic blends of A and B without P (see BLENDED).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.spatial import cKDTree

from powerhead.app.external.nc_check import check_nc_file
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
    "inverse_time": [
        "G21 G90 G61 G93",
        "G1 X10 Y5 F60",
        "G1 A5 B5 F40",
        "G1 X0 Y0 A0 B0 F30",
        "G94",
    ],
    # Feed per revolution follows the spindle's speed feedback (the exported machine's is its
    # command): 0.5 mm/rev and 0.1 deg/rev at 1200 rev/min, in mm and in inch.
    "per_revolution": [
        "G21 G90 G61",
        "S1200 M3",
        "G95 G1 X20 Y10 F0.5",
        "G1 A5 F0.1",
        "G20",
        "G1 X0.2 Y0 F0.01",
        "G21",
        "G94 G1 X0 Y0 A0 F900",
        "M5",
    ],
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


#: Blended programs (G64), with what their joints are held to (mm): 0.01, or the blend
#: tolerance P when smaller. The parabolic blends of A and B without P are timed to about 2 ms,
#: which leaves 1.7e-3 deg of tool-axis path between the two in the blend, 0.012 mm at the
#: table through the head's ~0.4 m lever: held to 0.02 mm.
BLENDED: dict[str, tuple[float, list[str]]] = {
    "square_g64": (0.01, ["G21 G90 G64", "G1 X20 F1200", "G1 Y20", "G1 X0", "G1 Y0"]),
    "corners_3d_p": (
        0.01,
        ["G21 G90 G64 P0.05", "G1 X15 Y5 Z-4 F1500", "G1 X5 Y15 Z6", "G1 X-5 Y0 Z0", "G1 X0 Y0"],
    ),
    "zigzag_p": (
        0.01,
        ["G21 G90 G64 P0.2", *(f"G1 X{2 * i + 2} Y{(i % 2) * 3} F2000" for i in range(15))],
    ),
    "rotary_g64": (0.02, ["G21 G90 G64", "G1 A5 F600", "G1 B5", "G1 A0", "G1 B0"]),
    "mixed_p": (
        0.01,
        ["G21 G90 G64 P0.02", "G1 X10 A5 F600", "G1 Y10 B5", "G1 X0 A0", "G1 Y0 B0 Z3"],
    ),
    "arcs_g64": (
        0.01,
        ["G21 G90 G64 F600", "G1 X10", "G3 X10 Y10 I0 J5", "G1 X0", "G2 X0 Y0 I0 J-5"],
    ),
    "reversal_dwell": (
        0.01,
        ["G21 G90 G64", "G1 X5 F900", "G1 X10", "G4 P0.1", "G1 X15", "G1 X2", "G0 Z5", "G1 X0"],
    ),
    "inch_p": (
        0.01,
        ["G20 G90 G64 P0.002", "G1 X0.5 Y0.2 F40", "G1 X0.8 Y0.6", "G0 X0 Y0.3", "G0 Y0"],
    ),
}


def _text(lines: list[str]) -> str:
    return "\n".join([*lines, BACK, "M2", ""])


def _programs() -> dict[str, list[str]]:
    return {**PROGRAMS, **{name: lines for name, (_, lines) in BLENDED.items()}}


#: The programs shared out between two machines that run at once, about 50 s of motion each.
MACHINES = {
    "nc_a": ["rotary_inch", "mixed", "inverse_time", "per_revolution", "linear_mm"],
    "nc_b": ["linear_inch", "rapids", "arcs", *BLENDED],
}


def _plan_of(names: list[str]):  # type: ignore[no-untyped-def]
    def plan(files: dict[str, str]) -> tuple[list[str], dict[str, object]]:
        cmds = ["home"]
        for name in names:
            files[f"{name}.ngc"] = _text(_programs()[name])
            cmds += [f"program {name}.ngc", "wait 0.3"]
        return cmds, {}

    return plan


for _tag, _names in MACHINES.items():
    register(_tag, HEAD, _plan_of(_names))


@pytest.fixture(scope="module")
def recorded() -> dict[str, Run]:
    """The programs run on the exported machines (at once with the other machines' runs), by
    machine."""
    return {tag: runs()[tag][0] for tag in MACHINES}


def _machine(name: str) -> str:
    return next(tag for tag, names in MACHINES.items() if name in names)


@pytest.fixture(scope="module")
def predicted(tmp_path_factory: pytest.TempPathFactory) -> dict[str, ProgramResult]:
    tmp = tmp_path_factory.mktemp("nc")
    out = {}
    for name, lines in _programs().items():
        path = tmp / f"{name}.ngc"
        path.write_text(_text(lines))
        # Finer on the blended programs: their blend arcs have radii down to 0.07 mm, on which
        # 0.2 mm chords would sag by far more than the recording's digits.
        fine = name in BLENDED
        out[name] = check_nc_file(
            Path(path), HEAD, step_mm=0.01 if fine else 0.2, step_deg=0.005 if fine else 0.1
        )
    return out


def _bursts(run: Run) -> list[tuple[int, int]]:
    """Sample ranges [first, last] of motion, one per program (separated by rests)."""
    world = np.column_stack([run.column(a) for a in "XYZAB"])
    moving = np.flatnonzero(np.abs(np.diff(world, axis=0)).max(axis=1) > 0) + 1
    gaps = np.flatnonzero(np.diff(moving) > 200)  # 0.2 s at rest between programs
    starts = np.concatenate([[moving[0]], moving[gaps + 1]])
    ends = np.concatenate([moving[gaps], [moving[-1]]])
    return list(zip(starts.tolist(), ends.tolist(), strict=True))


def test_every_program_ran(recorded: dict[str, Run]) -> None:
    assert sorted(n for names in MACHINES.values() for n in names) == sorted(_programs())
    for tag, run in recorded.items():
        for r in run.results:
            assert r["ok"], r
        assert len(_bursts(run)) == len(MACHINES[tag])


def _burst(recorded: dict[str, Run], name: str) -> tuple[Run, int, int]:
    run = recorded[_machine(name)]
    first, last = _bursts(run)[MACHINES[_machine(name)].index(name)]
    return run, first, last


@pytest.mark.parametrize(
    ("name", "rel"), [(n, 0.01) for n in PROGRAMS] + [(n, 0.03) for n in BLENDED]
)
def test_duration_within_1_percent_under_g61_and_3_percent_under_g64(
    recorded: dict[str, Run], predicted: dict[str, ProgramResult], name: str, rel: float
) -> None:
    run, first, last = _burst(recorded, name)
    # A dwell's rest is inside the burst: the machine stands still there.
    measured = (last - first + 1) * run.period
    assert predicted[name].duration == pytest.approx(measured, rel=rel), (
        predicted[name].duration,
        measured,
    )


@pytest.mark.parametrize("name", list(_programs()))
def test_joints_at_the_same_path_point_within_10_um(
    recorded: dict[str, Run], predicted: dict[str, ProgramResult], name: str
) -> None:
    run, first, last = _burst(recorded, name)
    world = np.column_stack([run.column(a) for a in "XYZAB"])
    joints = np.column_stack([run.column(j) for j in ("tx", "ty", "q1", "q2", "q3")])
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
    # for 0.2 mm steps on a 5 mm radius, 0.8 µm for 0.05 mm on a blend arc of 0.4 mm).
    assert best.max() < 2e-3
    assert np.abs(got - want).max() <= (BLENDED[name][0] if name in BLENDED else 0.01)
