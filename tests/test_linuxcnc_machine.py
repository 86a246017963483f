"""The exported LinuxCNC machine protects the head: real LinuxCNC (milltask + motmod in
userspace), headless, driven through its Python module, recorded every servo period.

For every Table 1 class (stroke, revolute joint, α, β, δ, z_tool) an MDI move and a program
move whose end point breaks it are refused before they start, naming the line, and a world jog
that would break it is stopped by the guard; moves that pass outside on the way are stopped
too, at the highest feed and in rapids. Every recorded sample is inside by the exact check
(every margin >= 0), no leg runs past its speed or acceleration, the machine stays enabled and
a move back inside runs. Inside moves and the paper's Section 5 circle run to the end with the
joints of powerhead's machine IK, and G43 at a tilt gives the joints of ``powerhead nc``.
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from powerhead.app.cli.commands.nc import verdict_of
from powerhead.app.external.nc_check import check_nc_file
from powerhead.calibration.simulation import BuildErrors, built_with_errors
from powerhead.constraints.margins import margins_of
from powerhead.kinematics.attitude import attitude_from_nutation, nutation_from_attitude
from powerhead.kinematics.machine_kinematics import machine_inverse
from powerhead.limits.checks.as_built_check import AsBuiltExactCheck
from powerhead.limits.checks.exact_check import EXACT_NAMES, ExactCheck
from powerhead.limits.controller.linuxcnc import LENGTH_ROWS
from powerhead.limits.paths.axis_limits import MAX_TOOL_MM, derive_axis_limits
from powerhead.robot.as_built import AsBuiltHead, drawing_of
from powerhead.robot.head import Head, Limits
from powerhead.robot.machine import Machine
from tests.linuxcnc_machine import (
    AXES,
    Run,
    g0,
    homed_rows,
    refused,
    register,
    runs,
    stopped,
    unavailable,
)

pytestmark = pytest.mark.skipif(unavailable() is not None, reason=str(unavailable()))

HEAD, MACHINE = Head(), Machine()
#: A valid head whose β limit binds inside its workspace (the paper's 90° never does: its
#: spherical joints reach 61.6° at most).
BETA_HEAD = replace(HEAD, name="beta40", limits=replace(Limits(), beta_max=math.radians(40.0)))
CLASSES = {
    "stroke": range(0, 6),
    "revolute": range(6, 12),
    "alpha": range(12, 15),
    "beta": range(15, 18),
    "delta": range(18, 21),
    "z_tool": range(21, 22),
}
#: World jogs, each from an inside start (X, Y, Z mm, A, B deg) along one axis, that leave the
#: protected set by breaking one class first (the test checks which).
JOGS = {
    "stroke": ((0, 0, 152.9, -16.1, -32.1), "Z", -1),
    "revolute": ((0, 0, 156.5, 8.1, -8.1), "A", 1),
    "alpha": ((0, 0, 136.5, -12.6, -21.9), "A", 1),
    "delta": ((0, 0, 232.1, 2.9, -14.0), "A", -1),
    "z_tool": ((0, 0, 241.6, -19.1, 8.6), "Z", -1),
}
BETA_JOG = ((0, 0, 100.0, 0.0, 20.0), "B", 1)
#: A straight move between two inside poses that passes outside (the stroke) on the way.
THROUGH = ((0, 0, 215.7, 27.4, 15.4), (0, 0, 258.0, -32.9, 9.8))
FAST = 100000  # F, far above every axis limit: the planner clips it


def _margins(head: Head | AsBuiltHead, world: np.ndarray, tool: float = 0.0) -> np.ndarray:
    """(22, N) Table 1 margins of world samples (of a head as built: its own); -inf where
    unreachable."""
    inv = machine_inverse(head, MACHINE, world, tool)
    m = margins_of(drawing_of(head), inv.head_pose).values
    return np.where(inv.reachable[None], m, -np.inf)


def _exit(
    head: Head | AsBuiltHead, start: tuple[float, ...], axis: str, sign: int
) -> tuple[str, float]:
    """The class broken first along the jog line and the axis value where it is broken."""
    k = AXES.index(axis)
    t = np.arange(0.0, 500.0, 0.01)
    world = np.repeat(np.array(start, dtype=float)[None], len(t), axis=0)
    world[:, k] += sign * t
    m = _margins(head, world)
    out = np.flatnonzero(~(m >= 0).all(axis=0))
    assert out.size, f"the jog from {start} along {axis} never leaves"
    row = int(np.argmin(m[:, out[0]]))
    cls = next(c for c, rows in CLASSES.items() if row in rows)
    return cls, float(world[out[0], k])


def _circle() -> str:
    """The paper's Section 5 experiment: z_tool 1.1687 m (Z = 0), θ = 30°, ψ 0 → 360°."""
    psi = np.radians(np.arange(0.0, 361.0, 2.0))
    alpha, beta = attitude_from_nutation(np.full_like(psi, np.radians(30.0)), psi)
    lines = ["G21 G90 G94 G64", "G1 X0 Y0 Z0 F3000"]
    lines += [
        f"G1 A{np.degrees(a):.5f} B{np.degrees(b):.5f} F{FAST}"
        for a, b in zip(alpha, beta, strict=True)
    ]
    return "\n".join([*lines, "G0 A0 B0", "M2", ""])


def _class_commands(
    head: Head | AsBuiltHead, jogs: dict[str, tuple], files: dict[str, str], first: int
) -> tuple[list[str], dict[str, dict[str, int]]]:
    """Per class: go to a start 4 units before the exit, an MDI move and a program move
    ending 1 unit past it, a jog out (to half a unit before the axis limit), and the way back; the
    index of each command (counting from ``first``)."""
    limits = derive_axis_limits(head, MACHINE, tool_length=MAX_TOOL_MM)
    cmds: list[str] = []
    where: dict[str, dict[str, int]] = {}
    for cls, (line_start, axis, sign) in jogs.items():
        broken, at = _exit(head, line_start, axis, sign)
        assert broken == cls, f"the {cls} case breaks {broken} first"
        k = AXES.index(axis)
        start = list(line_start)
        start[k] = at - 4.0 * sign
        assert (_margins(head, np.array([start])) > 0).all()
        end = at + 1.0 * sign
        beyond = list(start)
        beyond[k] = end
        assert not (_margins(head, np.array([beyond])) >= 0).all()
        far = float((limits.upper if sign > 0 else limits.lower)[k] - 0.5 * sign)
        assert sign * (far - at) > 0, "the exit must lie inside the axis travel"
        go = g0(start)
        files[f"{cls}.ngc"] = "\n".join(
            ["G21 G90 G94", go, f"G1 {axis}{end:.4f} F{FAST}", "M2", ""]
        )
        ix = where.setdefault(cls, {})
        ix["start"] = first + len(cmds)
        cmds.append("mdi " + go)
        ix["mdi"] = first + len(cmds)
        cmds.append(f"mdi G1 {axis}{end:.4f} F{FAST}")
        ix["program"] = first + len(cmds)
        cmds.append(f"program {cls}.ngc")
        cmds.append("mdi " + go)
        ix["jog"] = first + len(cmds)
        cmds.append(f"jog {axis} {60 * limits.velocity[k]:.4f} {far - start[k]:.4f}")
        ix["back"] = first + len(cmds)
        cmds.append("mdi " + go)
    return cmds, where


def _session_inside(files: dict[str, str]) -> tuple[list[str], dict[str, object]]:
    """Inside moves, the circle, leg speed in a move, a rapid and a jog, G43 at a tilt."""
    files["circle.ngc"] = _circle()
    files["speed.ngc"] = "\n".join(
        ["G21 G90", "G0 X0 Y0 Z0 A0 B0", f"G1 Z150 A-20 B25 F{FAST}", "G0 Z0 A0 B0", "M2", ""]
    )
    for tag, word in (("a30", "A30"), ("b20", "B20")):
        files[f"g43_{tag}.ngc"] = "\n".join(
            ["G21 G90 G49", "G0 X0 Y0 Z0 A0 B0", "T2 M6", "G43 H2", f"G1 {word} X5 Y-3 F{FAST}",
             "M2", ""]
        )  # fmt: skip
    cmds = ["home", "mdi G1 Z-20 F600", "mdi G1 A10 B-5 F600", "mdi G0 X20 Y-10 Z40 A-15 B20"]
    cmds += ["mdi G0 X0 Y0 Z0 A0 B0"]
    where: dict[str, object] = {"inside": 1, "circle": len(cmds)}
    cmds.append("program circle.ngc")
    where["speed"] = len(cmds)
    cmds += ["mdi G0 A35", "mdi G0 A0", "program speed.ngc", f"jog B {FAST} 30", "mdi G0 A0 B0"]
    where["g43"] = len(cmds)
    # G49 at the tilt the program ends at: refused, motion off; then on again and back.
    cmds += ["program g43_a30.ngc", "mdi G49", "on", "mdi G0 A0 B0"]
    cmds += ["program g43_b20.ngc", "mdi G49", "on", "mdi G0 A0 B0"]
    return cmds, where


def _session_limits(files: dict[str, str]) -> tuple[list[str], dict[str, object]]:
    """Every class of the paper's head, and a move that passes outside (feed, rapid, program)."""
    cmds, per_class = _class_commands(HEAD, JOGS, files, first=1)
    cmds = ["home", *cmds]
    where: dict[str, object] = {"classes": per_class}
    a, b = THROUGH
    files["through.ngc"] = "\n".join(["G21 G90", g0(a), f"G1 {g0(b)[3:]} F{FAST}", "M2", ""])
    where["through"] = len(cmds)
    cmds += ["mdi " + g0(a), f"mdi G1 {g0(b)[3:]} F{FAST}", "mdi " + g0(a)]
    cmds += ["mdi " + g0(b), "mdi " + g0(a)]
    cmds += ["program through.ngc", "mdi " + g0(a)]
    # The moves that ran to completion on the machine powerhead exported before it protected
    # the head: z_tool, α, δ and a revolute joint.
    where["examples"] = len(cmds)
    for start, move in (("Z0", "G1 Z-100 F600"), ("Z170", "G1 A40 B-40 F600"),
                        ("Z50", "G1 A-40 F600"), ("Z200", "G1 A-32 B-40 F600")):  # fmt: skip
        cmds += [f"mdi G0 X0 Y0 {start} A0 B0", f"mdi {move}"]
    return cmds, where


def _session_beta(files: dict[str, str]) -> tuple[list[str], dict[str, object]]:
    cmds, per_class = _class_commands(BETA_HEAD, {"beta": BETA_JOG}, files, first=1)
    return ["home", *cmds], {"classes": per_class}


#: A head as built with the issue's build errors (joints ±0.5 mm, axes ±0.1°, encoder zeros
#: ±0.3 mm), and lines from inside along which its limits lie away from the drawing's: its
#: own exit first ("sooner") or the drawing's first ("later"), and the class it breaks.
AS_BUILT = built_with_errors(HEAD, BuildErrors(), np.random.default_rng(7))[0]
AS_BUILT_LINES = {
    "revolute sooner": ((0, 0, 156.5, 8.1, -8.1), "A", 1, "revolute"),
    "stroke sooner": ((0, 0, 152.9, -16.1, -32.1), "Z", 1, "stroke"),
    "revolute later": ((0, 0, 232.1, 2.9, -14.0), "B", 1, "revolute"),
    "stroke later": ((0, 0, 156.5, 8.1, -8.1), "Z", 1, "stroke"),
}
AS_BUILT_INSIDE = (
    "G1 Z-20 F600",
    "G1 A10 B-5 F600",
    "G0 X20 Y-10 Z40 A-15 B20",
    "G0 X0 Y0 Z0 A0 B0",
)


def _session_as_built(files: dict[str, str]) -> tuple[list[str], dict[str, object]]:
    """The head as built: inside moves; per line, a move to the point halfway between its exit
    and the drawing's (refused where the head as built leaves first, run where the drawing
    does), a jog out (stopped) and the way back."""
    cmds = ["home", *(f"mdi {m}" for m in AS_BUILT_INSIDE)]
    limits = derive_axis_limits(AS_BUILT, MACHINE, tool_length=MAX_TOOL_MM)
    where: dict[str, object] = {"inside": 1}
    for case, (line, axis, sign, cls) in AS_BUILT_LINES.items():
        broken, at_built = _exit(AS_BUILT, line, axis, sign)
        assert broken == cls, f"{case}: the head as built breaks {broken} first"
        _, at_drawing = _exit(HEAD, line, axis, sign)
        sooner = sign * (at_drawing - at_built) > 0
        assert sooner == case.endswith("sooner"), (case, at_built, at_drawing)
        assert abs(at_drawing - at_built) >= 0.1, (case, at_built, at_drawing)
        k = AXES.index(axis)
        start = list(line)
        start[k] = min(at_built, at_drawing, key=lambda v: sign * v) - 8.0 * sign
        pre = list(start)
        pre[k] = start[k] - 12.0 * sign
        between = list(start)
        between[k] = 0.5 * (at_built + at_drawing)
        built_in = (_margins(AS_BUILT, np.array([between])) >= 0).all()
        drawing_in = (_margins(HEAD, np.array([between])) >= 0).all()
        assert built_in != sooner and drawing_in == sooner, case
        far = float((limits.upper if sign > 0 else limits.lower)[k] - 0.5 * sign)
        # From the home pose, at a rapid to 20 units before the exit and at F1200 on (G61: no
        # corner arrives moving), whose straight ways stay inside; then the move to halfway at
        # F120, slow enough that the guard's braking way stays short of the nearer limit.
        for a_pt, b_pt in (([0.0] * 5, pre), (pre, start)):
            seg = (
                np.array(a_pt)
                + (np.array(b_pt) - np.array(a_pt)) * np.linspace(0, 1, 2001)[:, None]
            )
            assert (_margins(AS_BUILT, seg) > 0).all(), (case, a_pt, b_pt)
        to_start = "G1 " + g0(start)[3:] + " F1200"
        cmds.append("mdi G0 X0 Y0 Z0 A0 B0")
        where[case] = len(cmds)
        cmds += ["mdi " + g0(pre), "mdi " + to_start, f"mdi G1 {axis}{between[k]:.4f} F120"]
        cmds += [
            "mdi " + to_start,
            f"jog {axis} {60 * limits.velocity[k]:.4f} {far - start[k]:.4f}",
            "mdi " + to_start,
        ]
        name = case.replace(" ", "_") + ".ngc"
        files[name] = "\n".join(
            ["G21 G90 G94 G61", g0(pre), to_start, f"G1 {axis}{between[k]:.4f} F120", "M2", ""]
        )
        cmds += ["mdi G0 X0 Y0 Z0 A0 B0", f"program {name}"]
        if case == "stroke later":
            # A rapid to 1 mm before the limit: the guard stops it on its way.
            near = list(line)
            near[k] = at_built - 1.0 * sign
            files["rapid_near.ngc"] = "\n".join(
                ["G21 G90 G94", "G0 X0 Y0 Z0 A0 B0", g0(near), "M2", ""]
            )
            cmds += ["mdi G0 X0 Y0 Z0 A0 B0", "program rapid_near.ngc", "mdi G0 X0 Y0 Z0 A0 B0"]
    return cmds, where


SESSIONS = {
    "inside": (HEAD, _session_inside),
    "limits": (HEAD, _session_limits),
    "beta": (BETA_HEAD, _session_beta),
    "built": (AS_BUILT, _session_as_built),
}


for _tag, (_head, _plan) in SESSIONS.items():
    register(_tag, _head, _plan)


@pytest.fixture(scope="module")
def sessions() -> dict[str, tuple[Run, dict]]:
    """Three machines (inside moves, the paper head's limits, the β head's), run at once with
    the other test modules' machines."""
    return {tag: run for tag, run in runs().items() if tag in SESSIONS}


def _check_samples(run: Run, head: Head | AsBuiltHead) -> dict[str, float]:
    """Every recorded sample after homing inside (by the exact check of the head the machine
    is for: of a head as built, its own, on the legs' readings), no leg past its speed or
    acceleration."""
    rows = homed_rows(run)
    legs = np.column_stack([run.column(f"q{i}") for i in (1, 2, 3)])[rows]
    tool = run.column("tool")[rows]
    check = AsBuiltExactCheck(head) if isinstance(head, AsBuiltHead) else ExactCheck(head)
    res = check.margins(1e-3 * legs)
    assert res.converged.all()
    smallest = res.values.min(axis=0)
    worst = int(np.argmin(smallest))
    lengths = res.values[list(LENGTH_ROWS)].min()
    angles = np.delete(res.values, list(LENGTH_ROWS), axis=0).min()
    assert smallest.min() >= 0.0, (
        f"sample {worst} outside by {-smallest.min():.3g}: "
        f"{EXACT_NAMES[int(np.argmin(res.values[:, worst]))]}"
    )
    # Speed and acceleration of the legs (mm/s, mm/s²), except across a tool-length change.
    steady = np.diff(tool) == 0
    speed = np.abs(np.diff(legs, axis=0)) / run.period
    accel = np.abs(np.diff(legs, n=2, axis=0)) / run.period**2
    ok2 = steady[1:] & steady[:-1]
    v_max = 1e3 * MACHINE.leg_speed_max
    a_max = 1e3 * MACHINE.leg_accel_max
    assert speed[steady].max() <= v_max * (1 + 1e-9), speed[steady].max()
    assert accel[ok2].max() <= a_max * (1 + 1e-6), accel[ok2].max()
    return {
        "length": float(lengths),
        "angle": float(angles),
        "speed": float(speed[steady].max()),
        "accel": float(accel[ok2].max()),
    }


@pytest.mark.parametrize("tag", list(SESSIONS))
def test_every_sample_inside_and_legs_within_their_limits(
    sessions: dict[str, tuple[Run, dict]], tag: str
) -> None:
    run, _ = sessions[tag]
    stats = _check_samples(run, SESSIONS[tag][0])
    print(
        f"\n{tag}: smallest margins of any sample {stats['length'] * 1e3:.4f} mm, "
        f"{math.degrees(stats['angle']):.4f}°; "
        f"fastest leg {stats['speed']:.2f} mm/s; largest leg acceleration "
        f"{stats['accel']:.1f} mm/s²"
    )


def test_inside_moves_and_the_section5_circle_run_with_the_machine_ik(
    sessions: dict[str, tuple[Run, dict]],
) -> None:
    run, info = sessions["inside"]
    where = info["where"]
    # The guard: FAULT ("not homed") until homing, OK at the home pose after it.
    assert run.column("state")[0] == 3 and run.results[0]["guard_state"] == 0
    for r in [*run.results[: where["circle"] + 1]]:
        assert r["ok"], r
        want = machine_inverse(HEAD, MACHINE, np.array([r["world"]])).joints[0]
        np.testing.assert_allclose(r["joints"], want, rtol=0, atol=1e-6)
    # Every servo period: the joints are LinuxCNC's cubic interpolation of powerhead's machine
    # IK of the planned axes (a uniform B-spline, (p[k-1] + 4 p[k] + p[k+1]) / 6, 3 periods
    # behind in the feedback), to the recording's 6 decimals, wherever no tool is loaded and
    # motion is on.
    world = np.column_stack([run.column(a) for a in AXES])
    joints = np.column_stack([run.column(j) for j in ("tx", "ty", "q1", "q2", "q3")])
    ik = machine_inverse(HEAD, MACHINE, world).joints
    spline = (ik[:-2] + 4.0 * ik[1:-1] + ik[2:]) / 6.0  # centred on k + 1
    k = np.arange(homed_rows(run).start + 10, len(world) - 4)
    steady = (run.column("tool") == 0) & (run.column("enabled") == 1)
    k = k[steady[k] & steady[k + 2] & steady[k + 4]]
    assert len(k) > 50_000
    assert np.abs(joints[k + 4] - spline[k]).max() <= 1e-5
    # The circle ran: θ = 30° at every ψ (in 10° bins), at z_tool 1.1687 m.
    theta, psi = nutation_from_attitude(np.radians(world[:, 3]), np.radians(world[:, 4]))
    on = (np.abs(np.degrees(theta) - 30.0) < 0.01) & (np.abs(world[:, 2]) < 1e-9)
    assert np.histogram(np.degrees(psi[on]) % 360.0, bins=36, range=(0, 360))[0].min() > 0


@pytest.mark.parametrize("cls", list(JOGS))
def test_each_class_is_refused_or_stopped_and_the_way_back_runs(
    sessions: dict[str, tuple[Run, dict]], cls: str
) -> None:
    run, info = sessions["limits"]
    _class_results(run, info["where"]["classes"][cls])


def test_beta_is_refused_or_stopped_on_a_head_where_it_binds(
    sessions: dict[str, tuple[Run, dict]],
) -> None:
    run, info = sessions["beta"]
    _class_results(run, info["where"]["classes"]["beta"])


def _class_results(run: Run, ix: dict[str, int]) -> None:
    assert run.results[ix["start"]]["ok"], run.results[ix["start"]]
    refused(run.results[ix["mdi"]])
    refused(run.results[ix["program"]], line=3)
    stopped(run.results[ix["jog"]])
    assert run.results[ix["back"]]["ok"], run.results[ix["back"]]


def _stops(run: Run) -> list[tuple[float, float, float]]:
    """Each stop the guard requested: (how far the legs went on from the request until they
    stood still, the way the guard predicted then, the legs' fastest speed then), mm, mm,
    mm/s."""
    stop = run.column("stop")
    legs = np.column_stack([run.column(f"q{i}") for i in (1, 2, 3)])
    out = []
    for k in np.flatnonzero(np.diff(stop) > 0) + 1:
        moving = np.abs(np.diff(legs[k:], axis=0)).max(axis=1) > 0
        rest = k + (int(np.argmin(moving)) if not moving.all() else len(moving))
        went = float(np.abs(legs[rest] - legs[k]).max())
        speed = float(np.abs(legs[k] - legs[k - 1]).max() / run.period)
        out.append((went, float(run.column("brake_mm")[k]), speed))
    return out


def test_the_guard_stops_within_the_way_it_predicts(
    sessions: dict[str, tuple[Run, dict]],
) -> None:
    run, _ = sessions["limits"]
    stops = _stops(run)
    assert len(stops) >= 8  # five jogs and three moves through
    for went, predicted, _ in stops:
        assert went <= predicted + 1e-6, stops
    print("\nstops (legs' speed at the request, way they went on, the way predicted):")
    for went, predicted, speed in stops:
        print(f"  {speed:7.1f} mm/s  {went:6.3f} mm  <= {predicted:6.3f} mm")


def test_moves_passing_outside_stop_before_the_limit(
    sessions: dict[str, tuple[Run, dict]],
) -> None:
    run, info = sessions["limits"]
    a, b = THROUGH
    line = np.linspace(0, 1, 2001)[:, None]
    seg = np.array(a) + (np.array(b) - np.array(a)) * line
    assert not (_margins(HEAD, seg) >= 0).all(), "the move must pass outside"
    k = info["where"]["through"]
    assert run.results[k]["ok"], run.results[k]
    for move in (k + 1, k + 3, k + 5):  # G1 at the highest feed, G0, the program
        stopped(run.results[move])
        assert run.results[move + 1]["ok"], run.results[move + 1]


def test_the_moves_an_unprotected_machine_ran_are_refused(
    sessions: dict[str, tuple[Run, dict]],
) -> None:
    run, info = sessions["limits"]
    k = info["where"]["examples"]
    for j in range(4):
        assert run.results[k + 2 * j]["ok"], run.results[k + 2 * j]
        refused(run.results[k + 2 * j + 1])


def test_leg_speed_is_kept_in_moves_rapids_and_jogs(
    sessions: dict[str, tuple[Run, dict]],
) -> None:
    run, info = sessions["inside"]
    k = info["where"]["speed"]
    for r in run.results[k : k + 5]:
        assert r["ok"], r
    limits = derive_axis_limits(HEAD, MACHINE, tool_length=MAX_TOOL_MM)
    assert limits.joint_speed[2:].max() <= 1e3 * MACHINE.leg_speed_max * (1 + 1e-9)


def test_g43_at_a_tilt_gives_the_joints_of_powerhead_nc(
    sessions: dict[str, tuple[Run, dict]], tmp_path: Path
) -> None:
    run, info = sessions["inside"]
    k = info["where"]["g43"]
    for offset, tag in ((0, "a30"), (4, "b20")):
        r = run.results[k + offset]
        assert r["ok"], r
        program = tmp_path / f"g43_{tag}.ngc"
        program.write_text(info["files"][f"g43_{tag}.ngc"])
        nc = check_nc_file(program, tool_lengths_mm={2: 50.0})
        np.testing.assert_allclose(r["joints"], nc.joints[-1], rtol=0, atol=1e-6)
        # G49 at that tilt: refused by the kinematics (motion off, legs where they were) ...
        g49 = run.results[k + offset + 1]
        assert any("kinematicsInverse failed" in e for e in g49["errors"]), g49
        np.testing.assert_allclose(g49["joints"], r["joints"], rtol=0, atol=1e-9)
        # ... then on again, and back to the vertical.
        assert run.results[k + offset + 2]["ok"] and run.results[k + offset + 3]["ok"]


def test_programs_the_machine_stops_are_the_ones_powerhead_nc_says_leave_on_that_line(
    sessions: dict[str, tuple[Run, dict]], tmp_path: Path
) -> None:
    """LinuxCNC refused each class's program on line 3 and stopped through.ngc on line 3:
    ``powerhead nc``, from where the machine stood, says they leave on line 3."""
    for tag in ("limits", "beta"):
        run, info = sessions[tag]
        head = SESSIONS[tag][0]
        for name, text in info["files"].items():
            done = next(r for r in run.results if r["command"] == f"program {name}")
            if name == "through.ngc":  # stopped by the guard while on line 3
                assert done["guard_stops"] >= 1 and done["motion_line"] == 3, done
            else:  # refused before it started
                assert "on line 3 fails kinematicsInverse" in " ".join(done["errors"]), done
            g0 = text.splitlines()[1].split()[1:]
            start = tuple(float(word[1:]) for word in g0)
            path = tmp_path / name
            path.write_text(text)
            nc = check_nc_file(path, head, start=start)  # type: ignore[arg-type]
            assert nc.first_violation is not None and nc.first_violation["line"] == 3, name


def test_the_machine_of_a_head_as_built_runs_its_own_kinematics(
    sessions: dict[str, tuple[Run, dict]],
) -> None:
    """Inside moves end at the joints of the head as built's Newton IK (the legs: its readings),
    and every servo period's joints are LinuxCNC's interpolation of that IK."""
    run, _ = sessions["built"]
    for r in run.results[: 1 + len(AS_BUILT_INSIDE)]:
        assert r["ok"], r
        want = machine_inverse(AS_BUILT, MACHINE, np.array([r["world"]])).joints[0]
        np.testing.assert_allclose(r["joints"], want, rtol=0, atol=1e-6)
        drawn = machine_inverse(HEAD, MACHINE, np.array([r["world"]])).joints[0]
        assert np.abs(drawn - want).max() > 0.05  # the drawing's joints are not these
    world = np.column_stack([run.column(a) for a in AXES])
    joints = np.column_stack([run.column(j) for j in ("tx", "ty", "q1", "q2", "q3")])
    ik = machine_inverse(AS_BUILT, MACHINE, world).joints
    spline = (ik[:-2] + 4.0 * ik[1:-1] + ik[2:]) / 6.0
    k = np.arange(homed_rows(run).start + 10, len(world) - 4)
    steady = (run.column("tool") == 0) & (run.column("enabled") == 1)
    k = k[steady[k] & steady[k + 2] & steady[k + 4]]
    assert len(k) > 5_000
    assert np.abs(joints[k + 4] - spline[k]).max() <= 1e-5


@pytest.mark.parametrize("case", list(AS_BUILT_LINES))
def test_the_machine_of_a_head_as_built_protects_its_own_limits(
    sessions: dict[str, tuple[Run, dict]], case: str
) -> None:
    """Halfway between the head as built's limit and the drawing's: refused where the head as
    built leaves first (the drawing's machine would run it), run where the drawing does; a
    jog out is stopped by the guard, and the way back runs."""
    run, info = sessions["built"]
    k = info["where"][case]
    for j in (k, k + 1, k + 3, k + 5):  # to the start, and back to it
        assert run.results[j]["ok"], run.results[j]
    if case.endswith("sooner"):
        refused(run.results[k + 2])
    else:
        assert run.results[k + 2]["ok"], run.results[k + 2]
    stopped(run.results[k + 4])


def test_powerhead_nc_on_the_head_as_built_says_what_its_machine_did(
    sessions: dict[str, tuple[Run, dict]], tmp_path: Path
) -> None:
    """Each line's program, from the home pose: refused on line 4 where the head as built
    leaves first, run to its end where the drawing does; ``powerhead nc`` on the head as built
    says "leaves on line 4" for the first and "inside" for the second, and on the drawing the
    opposite."""
    run, info = sessions["built"]
    for case in AS_BUILT_LINES:
        name = case.replace(" ", "_") + ".ngc"
        done = next(r for r in run.results if r["command"] == f"program {name}")
        path = tmp_path / name
        path.write_text(info["files"][name])
        built = check_nc_file(path, AS_BUILT)
        drawn = check_nc_file(path, HEAD)
        if case.endswith("sooner"):
            assert "on line 4 fails kinematicsInverse" in " ".join(done["errors"]), done
            assert built.first_violation is not None and built.first_violation["line"] == 4
            assert drawn.first_violation is None, drawn.first_violation
        else:
            assert done["ok"], done
            assert built.first_violation is None, built.first_violation
            assert drawn.first_violation is not None and drawn.first_violation["line"] == 4


def test_powerhead_nc_says_where_the_machine_s_guard_stops_a_program(
    sessions: dict[str, tuple[Run, dict]], tmp_path: Path
) -> None:
    """A rapid to 1 mm before a limit: inside all the way, but the guard stops it on line 3,
    since the legs would leave within their braking way; ``powerhead nc`` says it is stopped
    there, by the guard, on that line."""
    run, info = sessions["built"]
    done = next(r for r in run.results if r["command"] == "program rapid_near.ngc")
    stopped(done)
    assert done["motion_line"] == 3, done
    path = tmp_path / "rapid_near.ngc"
    path.write_text(info["files"]["rapid_near.ngc"])
    nc = check_nc_file(path, AS_BUILT)
    assert nc.first_violation is None, nc.first_violation  # inside all the way
    assert nc.guard_stop is not None and nc.guard_stop["line"] == 3, nc.guard_stop
    assert verdict_of(nc) == "stopped"
