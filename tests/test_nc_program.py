"""NC programs through LinuxCNC's real rs274 interpreter, and the machine's kinematics."""

from __future__ import annotations

import csv
import json
import math
import shutil
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from conftest import DATA

from powerhead.app.cli import main
from powerhead.app.external.nc_check import check_nc_file
from powerhead.app.external.rs274 import interpret, numbered, read_tool_table
from powerhead.exceptions import HeadDescriptionError, InputError
from powerhead.kinematics.forward import forward_kinematics
from powerhead.kinematics.machine_kinematics import machine_forward, machine_inverse
from powerhead.limits.paths.axis_limits import machine_axis_limits
from powerhead.limits.paths.canonical import program_from_calls
from powerhead.limits.paths.nc_program import TOOL_AT_TILT, check_program
from powerhead.robot.head import Head
from powerhead.robot.machine import Machine

NC = DATA / "nc"
HEAD, MACHINE = Head(), Machine()


@pytest.fixture(scope="module", autouse=True)
def _rs274() -> None:
    assert shutil.which("rs274"), "LinuxCNC's rs274 is needed: make test installs linuxcnc-uspace"


def _run(name: str, *extra: str, tools: dict[int, float] | None = None):  # type: ignore[no-untyped-def]
    program = program_from_calls(interpret(NC / f"{name}.ngc", tools))
    return program, check_program(HEAD, MACHINE, program, *extra)  # type: ignore[arg-type]


def test_numbering_gives_source_lines() -> None:
    assert numbered("G0 X1\n\nN20 G1 X2\n/G1 X3\n") == "N1 G0 X1\n\nN3 G1 X2\n/N4 G1 X3\n"


def test_paper_experiment_is_inside(capsys: pytest.CaptureFixture[str]) -> None:
    _, res = _run("experiment")
    assert res.first_violation is None and res.inside.all()
    # The tool tip holds the work zero while the axis turns at θ = 30°.
    np.testing.assert_allclose(res.samples.world[:, :3], 0.0, atol=1e-12)
    theta = np.degrees(
        np.arccos(
            np.cos(np.radians(res.samples.world[1:, 3]))
            * np.cos(np.radians(res.samples.world[1:, 4]))
        )
    )
    assert np.abs(theta[-300:] - 30.0).max() < 0.2  # chords of a 5° polyline
    assert main(["nc", str(NC / "experiment.ngc")]) == 0
    assert capsys.readouterr().out.startswith("inside:")


def test_arc_middle_leaves_and_names_its_line() -> None:
    program, res = _run("arc_xz")
    arc = next(m for m in program.moves if m.kind == "arc")
    assert arc.line == 5 and arc.arc is not None and abs(abs(arc.arc[5]) - math.pi) < 1e-9
    first = res.first_violation
    assert first is not None and first["line"] == 5 and first["constraint"] == "z_tool"
    # The arc's two ends are inside: the violation is in its middle.
    on_arc = np.flatnonzero(res.samples.line == 5)
    assert res.inside[on_arc[0] - 1] and res.inside[on_arc[-1]]
    assert -100.0 - 1e-6 < first["world"]["Z"] < 0.0


def test_tilt_the_paper_accepts_breaks_a_joint(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    argv = [
        "nc",
        str(NC / "tilt_paper_accepts.ngc"),
        "--method",
        "paper",
        "--out",
        str(out),
        "--json",
    ]
    assert main(argv) == 1
    summary = json.loads(capsys.readouterr().out)
    assert summary["first_violation"]["line"] == 6
    assert summary["first_violation"]["constraint"].startswith("theta")
    assert summary["checks"]["paper"]["false_accepts"] > 0
    rows = list(csv.DictReader((out / "samples.csv").open()))
    assert rows[-1]["binding"] == "theta3_min" and rows[-1]["state"] == "outside"
    assert json.loads((out / "summary.json").read_text()) == summary
    assert (out / "legs_and_margins.png").read_bytes()[:4] == b"\x89PNG"


def test_inch_program_is_converted_to_mm(tmp_path: Path) -> None:
    program, res = _run("inch")
    assert program.units == "inch"
    assert res.samples.world[:, 0].max() == pytest.approx(25.4, abs=1e-9)
    # The same square in mm (F40 in/min = F1016 mm/min) runs the same path in the same time.
    mm = "G21 G90 G94\nG0 X0 Y0 Z0 A0 B0\nF1016\nG1 X25.4 Y0\nG1 X25.4 Y25.4\n"
    mm += "G1 X0 Y25.4\nG1 X0 Y0\nM2\n"
    same = check_nc_file(_program(tmp_path, "mm", mm), HEAD)
    assert res.duration == pytest.approx(same.duration, rel=1e-9)
    np.testing.assert_allclose(res.samples.world, same.samples.world, atol=1e-9)
    # Under G61 each side runs from rest to rest with the ramps of the axis it moves along.
    g61 = check_nc_file(_program(tmp_path, "g61", mm.replace("G94", "G94 G61")), HEAD)
    lim = machine_axis_limits(HEAD, MACHINE)
    v = 40 * 25.4 / 60
    want = sum(25.4 / v + v / lim.acceleration[k] for k in (0, 1, 0, 1))
    assert g61.duration == pytest.approx(want, rel=1e-9)
    # Under G64 the corners are blended: faster, by at most the four stops.
    assert want - 4 * v / lim.acceleration[:2].min() < res.duration < want


def test_g54_and_g92_offsets_shift_the_work_frame() -> None:
    _, res = _run("offsets")
    # From the home pose, G54 X10 puts G0 X0 at 10 mm; then G92 makes the current X0 read
    # G1 X0 ends at 10 + 5 mm.
    assert res.samples.world[0, 0] == pytest.approx(0.0, abs=1e-9)
    assert res.samples.world[res.samples.move == 0][-1, 0] == pytest.approx(10.0, abs=1e-9)
    assert res.samples.world[-1, 0] == pytest.approx(15.0, abs=1e-9)


def test_helix_stays_on_its_circle() -> None:
    _, res = _run("helix")
    w = res.samples.world[res.samples.line == 5]
    np.testing.assert_allclose(np.hypot(w[:, 0], w[:, 1]), 10.0, atol=1e-9)
    assert w[-1, 2] == pytest.approx(-5.0, abs=1e-9)
    angle = np.unwrap(np.arctan2(w[:, 1], w[:, 0]))
    assert angle[-1] - angle[0] == pytest.approx(2 * math.pi * (1 - 1 / len(w)), abs=1e-6)
    # Z goes down linearly with the angle.
    np.testing.assert_allclose(
        w[:, 2], -5.0 * (angle - angle[0] + 2 * math.pi / len(w)) / (2 * math.pi), atol=1e-6
    )


def test_tool_length_offset_moves_the_tip_along_the_axis() -> None:
    _, res = _run("tool_length", tools={2: 50.0})
    assert np.all(res.samples.tool_length == pytest.approx(50.0))
    world, ok = machine_forward(HEAD, MACHINE, res.joints, res.samples.tool_length)
    assert ok.all()
    np.testing.assert_allclose(world, res.samples.world, atol=1e-7)
    # Without the offset the same program needs other legs: the gauge point moves 50 mm.
    _, bare = _run("tool_length", tools={2: 0.0})
    assert np.abs(bare.joints[:, 2:] - res.joints[:, 2:]).max() > 40.0


def test_interpreter_error_is_one_line(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["nc", str(NC / "error.ngc")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "line 3" in err[0] and "interpreter error" in err[0]


@pytest.mark.parametrize(
    "extra", [["--step-mm", "0"], ["--step-mm", "1e-9"], ["--step-deg", "nan"]]
)
def test_bad_steps_are_refused(extra: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["nc", str(NC / "helix.ngc"), *extra]) == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1


def test_missing_program(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["nc", str(tmp_path / "none.ngc")]) == 2
    assert "does not exist" in capsys.readouterr().err


def _random_world(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.column_stack(
        [
            rng.uniform(-100, 100, n),
            rng.uniform(-100, 100, n),
            rng.uniform(-100, 150, n),
            rng.uniform(-35, 35, n),
            rng.uniform(-35, 35, n),
        ]
    )


def test_machine_forward_after_inverse_is_the_identity() -> None:
    world = _random_world(20_000, 1)
    length = np.random.default_rng(2).uniform(0, 80, len(world))
    inv = machine_inverse(HEAD, MACHINE, world, length)
    assert inv.reachable.all()
    back, ok = machine_forward(HEAD, MACHINE, inv.joints, length)
    assert ok.all()
    np.testing.assert_allclose(back[:, :3], world[:, :3], rtol=0, atol=1e-9)  # mm
    np.testing.assert_allclose(back[:, 3:], world[:, 3:], rtol=0, atol=1e-9)  # deg


def test_table_cancels_the_parasitic_motion() -> None:
    # A and B change at fixed X, Y, Z: the tool tip computed from the legs and the table stays.
    a = np.linspace(-30, 30, 61)
    world = np.column_stack(
        [np.full(61, 12.0), np.full(61, -7.0), np.full(61, 20.0), a, 0.5 * a[::-1]]
    )
    joints = machine_inverse(HEAD, MACHINE, world).joints
    fk = forward_kinematics(HEAD, joints[:, 2:] * 1e-3).inverse(HEAD)
    tip_x = fk.tool_point[:, 0] * 1e3 - joints[:, 0]  # tool point over the table, mm
    tip_y = joints[:, 1] - fk.tool_point[:, 1] * 1e3
    np.testing.assert_allclose(tip_x, 12.0, atol=1e-9)
    np.testing.assert_allclose(tip_y, -7.0, atol=1e-9)
    np.testing.assert_allclose((MACHINE.z_zero - fk.tool_point[:, 2]) * 1e3, 20.0, atol=1e-9)
    assert np.ptp(joints[:, 0]) > 50.0  # the table really moves


def test_a_feed_too_fast_for_the_legs_is_clipped_by_the_axis_limits() -> None:
    _, res = _run("fast_tilt")
    # F6000 deg/min of A alone: the machine's A limit (derived so that no leg runs past
    # leg_speed_max) clips it, as LinuxCNC's planner does.
    lim = machine_axis_limits(HEAD, MACHINE)
    v_a, a_a = lim.velocity[3], 0.5 * lim.acceleration[3]
    assert res.first_violation is None
    assert res.duration == pytest.approx(20.0 / v_a + v_a / a_a, rel=1e-9)
    assert np.abs(res.leg_speed).max() <= MACHINE.leg_speed_max
    # Speed is the change of the legs over time: integrating it gives the legs back.
    dq = np.diff(res.joints[:, 2:], axis=0) * 1e-3
    np.testing.assert_allclose(dq, res.leg_speed[1:] * np.diff(res.samples.t)[:, None], atol=1e-12)


def test_compiled_machine_kernel_equals_numpy() -> None:
    from powerhead.constraints.margins import margins_of
    from powerhead.limits.paths.machine_kernel import N_TABLE1, machine_batch, machine_params

    world = _random_world(50_000, 7)
    world[:10, 3] = 95.0  # θ past 90°: no head pose
    world[10:20, 2] = np.nan
    length = np.random.default_rng(8).uniform(0, 80, len(world))
    n = len(world)
    joints, margins = np.empty((n, 5)), np.empty((N_TABLE1, n))
    reachable, smallest, row = np.empty(n, dtype=bool), np.empty(n), np.empty(n, dtype=np.intp)
    machine_batch(
        machine_params(HEAD), HEAD.a, HEAD.e, HEAD.limits.q_min, MACHINE.z_zero,
        world, length, joints, margins, reachable, smallest, row,
    )  # fmt: skip
    inv = machine_inverse(HEAD, MACHINE, world, length)
    assert (reachable == inv.reachable).all() and not reachable[:20].any()
    ok = inv.reachable
    np.testing.assert_allclose(joints[ok], inv.joints[ok], rtol=0, atol=1e-9)  # mm
    ref = margins_of(HEAD, inv.head_pose).values
    np.testing.assert_allclose(margins[:, ok], ref[:, ok], rtol=0, atol=1e-12)
    assert (margins[:, ~ok] == -np.inf).all()
    np.testing.assert_array_equal(smallest, margins.min(axis=0))
    np.testing.assert_array_equal(row[ok], margins[:, ok].argmin(axis=0))


def test_out_dir_has_samples_summary_plot_and_animation(tmp_path: Path) -> None:
    """The files of --out, written on both cores; and after this process has talked to a
    meshcat server (its ZeroMQ context made), which a forked child cannot use: the page is
    written here and the child's part still ends."""
    from powerhead.app.browser.viewer import pose_frames, write_page

    write_page(HEAD, pose_frames(HEAD, np.array([0.65]), np.array([0.1]), np.array([0.0])),
               None, tmp_path / "before.html")  # fmt: skip
    out = tmp_path / "run"
    assert main(["nc", str(NC / "helix.ngc"), "--out", str(out)]) == 0
    rows = list(csv.DictReader((out / "samples.csv").open()))
    assert rows[0].keys() >= {
        "t",
        "line",
        "X",
        "tx",
        "q1",
        "v1_mm_s",
        "min_margin",
        "binding",
        "state",
    }
    assert {r["state"] for r in rows} == {"inside"}
    summary = json.loads((out / "summary.json").read_text())
    assert summary["inside"] is True and summary["per_line"]["5"]["margin"] > 0
    page = (out / "program.html").read_text()
    assert "<html" in page.lower() and "animation" in page.lower()


def test_machine_table_round_trip(tmp_path: Path) -> None:
    from powerhead.robot import head_file

    path = tmp_path / "h.toml"
    machine = Machine(z_zero=1.2, tx_min=-0.3, leg_speed_max=0.4)
    head_file.save(HEAD, path, machine)
    assert head_file.load(path) == HEAD and head_file.load_machine(path) == machine
    assert head_file.load_machine(None) == Machine()
    assert main(["head", "--head", str(path), "--out", str(tmp_path / "copy.toml")]) == 0
    assert head_file.load_machine(tmp_path / "copy.toml") == machine
    text = path.read_text()
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace("tx_min = -0.3", "tx_min = 0.7"))
    with pytest.raises(HeadDescriptionError, match=r"machine\.tx_min"):
        head_file.load_machine(bad)
    bad.write_text(text + "spindle_rpm = 3\n")
    with pytest.raises(HeadDescriptionError, match=r"machine\.spindle_rpm"):
        head_file.load_machine(bad)


def test_full_turns_and_unmodelled_calls_are_listed() -> None:
    program, res = _run("full_turns")
    arc = next(m for m in program.moves if m.kind == "arc")
    assert arc.arc is not None and arc.arc[5] == pytest.approx(-4 * math.pi, abs=1e-12)
    w = res.samples.world[res.samples.line == 6]
    assert len(w) >= 2 * math.ceil(2 * math.pi * 10)  # two turns at 1 mm
    turned = np.unwrap(np.arctan2(w[:, 1], w[:, 0]))
    assert turned[-1] - turned[0] == pytest.approx(-4 * math.pi * (1 - 1 / len(w)), abs=1e-6)
    assert "SET_XY_ROTATION (G10 L2 R)" in res.unmodelled
    assert res.unmodelled["SET_XY_ROTATION (G10 L2 R)"] == 7


def test_without_the_interpreter_nc_says_how_to_install_it(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setenv("PATH", "/nonexistent")
    assert main(["nc", str(NC / "helix.ngc")]) == 4  # the set-up, not the input
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "apt-get install" in err[0] and "linuxcnc-uspace" in err[0]
    # The rest of powerhead works without it.
    assert main(["check", "--q", "0.6269", "0.8121", "0.8123"]) == 0


def _program(tmp_path: Path, name: str, text: str) -> Path:
    path = tmp_path / f"{name}.ngc"
    path.write_text(text)
    return path


def test_offsets_keep_their_length_through_unit_switches(tmp_path: Path) -> None:
    # G54 set in mm, then G20: the offset stays 10 mm (rs274 sends no new offset); G92 set in
    # inches, then G21: it stays 1 inch.
    text = "G21 G90 G61\nG10 L2 P1 X10 Y5\nG54\nG0 X0 Y0\nG20\nG0 X1\nG92 X0\nG21\nG0 X0\nM2\n"
    res = check_nc_file(_program(tmp_path, "units", text), HEAD)
    ends = [res.samples.world[res.samples.move == m][-1] for m in range(3)]
    assert ends[0][:2] == pytest.approx([10.0, 5.0], abs=1e-9)
    assert ends[1][0] == pytest.approx(10.0 + 25.4, abs=1e-9)
    assert ends[2][0] == pytest.approx(10.0 + 25.4, abs=1e-9)  # X0 with G92 X0 at X1 inch


def test_rotary_feeds_are_degrees_per_minute_in_inch_too(tmp_path: Path) -> None:
    # G20 G1 A5 F60: 5° at 60 °/min (not 60·25.4), from rest to rest (G64: half the
    # acceleration); A3 B3: along the combined length √18 °. Durations agree to 1 µs, a
    # thousandth of the servo period (the axis limits pass through printed INI values).
    lim = machine_axis_limits(HEAD, MACHINE)
    res = check_nc_file(_program(tmp_path, "rot", "G20 G90\nG1 A5 F60\nM2\n"), HEAD)
    assert res.duration == pytest.approx(
        5.0 / 1.0 + 1.0 / (0.5 * lim.acceleration[3]), rel=0, abs=1e-6
    )
    res = check_nc_file(_program(tmp_path, "ab", "G21 G90 G61\nG1 A3 B3 F120\nM2\n"), HEAD)
    length, v = math.hypot(3.0, 3.0), 2.0  # deg, deg/s
    a = length / max(3.0 / lim.acceleration[3], 3.0 / lim.acceleration[4])
    assert res.duration == pytest.approx(length / v + v / a, rel=0, abs=1e-6)


def test_the_first_move_starts_where_the_machine_stands(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = _program(tmp_path, "start", "G21 G90\nG1 Z270 F6000\nM2\n")
    res = check_nc_file(path, HEAD, start=(0.0, 0.0, 300.0, 0.0, 0.0))
    assert res.samples.world[0] == pytest.approx([0, 0, 300, 0, 0])
    # At Z300 the legs are below their stroke: the move from there leaves at its start.
    assert res.first_violation is not None and res.first_violation["line"] == 2
    assert res.first_violation["constraint"].startswith("q")
    assert main(["nc", str(path), "--from", "0,0,300,0,0"]) == 1
    assert main(["nc", str(path)]) == 0
    capsys.readouterr()
    assert main(["nc", str(path), "--from", "0,0,nan,0,0"]) == 2
    assert "--from" in capsys.readouterr().err


def test_unmodelled_motion_is_not_judged_inside(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["nc", str(NC / "full_turns.ngc")]) == 3
    assert "NOT JUDGED" in capsys.readouterr().out


def test_a_tool_length_change_at_a_tilt_is_refused_at_the_vertical_not(tmp_path: Path) -> None:
    tilt = "G21 G90\nG0 X0 Y0 Z0 A20 B0\nT2 M6\nG43 H2\nG1 A10 F300\nM2\n"
    res = check_nc_file(_program(tmp_path, "tilt", tilt), HEAD, tool_lengths_mm={2: 50.0})
    assert res.first_violation is not None
    assert res.first_violation["constraint"] == TOOL_AT_TILT and res.first_violation["line"] == 5
    upright = "G21 G90\nG0 X0 Y0 Z0 A0 B0\nT2 M6\nG43 H2\nG1 A10 F300\nG49\nG0 A0\nM2\n"
    res = check_nc_file(_program(tmp_path, "upright", upright), HEAD, tool_lengths_mm={2: 50.0})
    # A change at the vertical moves nothing: no jump, no leg too fast.
    assert res.first_violation is not None and res.first_violation["line"] == 7
    assert res.first_violation["constraint"] == TOOL_AT_TILT  # G49 at A10 is refused too
    res = check_nc_file(
        _program(tmp_path, "ok", upright.replace("G49\nG0 A0", "G0 A0\nG49")),
        HEAD,
        tool_lengths_mm={2: 50.0},
    )
    assert res.first_violation is None
    assert np.abs(res.leg_speed).max() <= MACHINE.leg_speed_max


def test_interpreter_set_up_as_linuxcnc_reads_it(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # A subroutine file in a folder of its own, called from line 2: its moves are line 2's.
    subs = tmp_path / "subs"
    subs.mkdir()
    (subs / "lift.ngc").write_text("o<lift> sub\nG0 Z#1\no<lift> endsub\nM2\n")
    main_ngc = _program(tmp_path, "main", "G21 G90\no<lift> call [12]\nM2\n")
    assert main(["nc", str(main_ngc), "--subroutine-path", str(subs), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["verdict"] == "inside" and list(summary["per_line"]) == ["2"]
    # Without the folder: the interpreter's error names the user's file and the calling line.
    assert main(["nc", str(main_ngc)]) == 2
    err = capsys.readouterr().err
    assert "main.ngc" in err and "program.ngc" not in err and "line 2:" in err
    # A tool table in LinuxCNC's format (lengths in mm).
    (tmp_path / "tools.tbl").write_text("T2 P2 Z50.0 D10 ;a 50 mm tool\n")
    tl = _program(tmp_path, "tl", "G21 G90\nT2 M6\nG43 H2\nG1 Z-10 F600\nM2\n")
    assert main(["nc", str(tl), "--tool-table", str(tmp_path / "tools.tbl"), "--json"]) == 0
    res = check_nc_file(tl, HEAD, tool_lengths_mm=read_tool_table(tmp_path / "tools.tbl"))
    assert res.samples.tool_length[-1] == pytest.approx(50.0)
    capsys.readouterr()
    (tmp_path / "bad.tbl").write_text("T2 P2 Zfifty\n")
    assert main(["nc", str(tl), "--tool-table", str(tmp_path / "bad.tbl")]) == 2
    assert "line 1" in capsys.readouterr().err


def test_lines_end_at_newlines_only_and_a_program_without_motion_is_inside(
    tmp_path: Path,
) -> None:
    text = "G21 G90 (a\u2028comment)\nG1 X2 F100\x0c\nG1 X3\r\nG1 X900\nM2\n"
    res = check_nc_file(_program(tmp_path, "lines", text), HEAD)
    assert res.first_violation is not None and res.first_violation["line"] == 4
    still = check_nc_file(_program(tmp_path, "still", "G21 G90\nM2\n"), HEAD)
    assert still.first_violation is None and still.duration == 0.0
    assert main(["nc", str(tmp_path / "still.ngc")]) == 0


def test_g64_blends_within_its_tolerance_and_keeps_the_promised_steps(tmp_path: Path) -> None:
    square = "G1 X20 F1200\nG1 Y20\nG1 X0\nG1 Y0\nM2\n"
    exact = check_nc_file(_program(tmp_path, "g61", "G21 G90 G61\n" + square), HEAD)
    blended = check_nc_file(_program(tmp_path, "g64", "G21 G90 G64 P0.05\n" + square), HEAD)
    # Blend arcs run the corners faster than exact stops, and the path stays within P of the
    # programmed one: the corners are cut by at most 0.05 mm.
    assert blended.duration < exact.duration - 0.01
    w = blended.samples.world
    corner = np.linalg.norm(w[:, :2] - [20.0, 0.0], axis=1)
    assert 0.0 < corner.min() <= 0.05 / (1 - math.sin(math.pi / 4)) * 1.0001
    on_x = (w[:, 0] < 19.0) & (w[:, 1] < 19.0)  # first side
    assert np.abs(w[on_x & (w[:, 0] > 1.0), 1]).max() <= 1e-9
    # Samples in time order, the tool point at most 1 mm and the axis 0.5 deg apart, through
    # the blend arcs and the parabolic blends of rotary moves alike (which halve the moves'
    # acceleration: slower than exact stops there).
    text = "G21 G90 G64\nG1 X20 F1200\nG1 Y20\nG1 X0 A4\nG1 Y0 A0 B3\nG1 B-2\nM2\n"
    mixed = check_nc_file(_program(tmp_path, "mixed", text), HEAD)
    assert (np.diff(mixed.samples.t) >= 0.0).all()
    step = np.diff(mixed.samples.world, axis=0)
    assert np.linalg.norm(step[:, :3], axis=1).max() <= 1.0 + 1e-9
    assert np.linalg.norm(step[:, 3:], axis=1).max() <= 0.5 + 1e-9


def test_a_dwell_adds_its_time_and_stops_the_blend(tmp_path: Path) -> None:
    base = "G21 G90 G64\nG1 X10 F600\nG1 X10 Y10\n"
    plain = check_nc_file(_program(tmp_path, "plain", base + "G1 X0\nM2\n"), HEAD)
    dwell = check_nc_file(_program(tmp_path, "dwell", base + "G4 P0.5\nG1 X0\nM2\n"), HEAD)
    # The dwell stands 0.5 s and makes the machine stop at the corner it would have blended.
    assert dwell.duration > plain.duration + 0.5
    at_corner = np.linalg.norm(dwell.samples.world[:, :2] - [10.0, 10.0], axis=1)
    assert at_corner.min() == pytest.approx(0.0, abs=1e-12)


def test_the_start_can_be_given_as_the_machines_joints(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from powerhead.app.cli.commands.nc import _start_joints
    from powerhead.kinematics.machine_kinematics import machine_inverse

    # The joints LinuxCNC shows at a tilted pose give that pose back (by the FK).
    pose = [5.0, -3.0, 20.0, 4.0, -3.0]
    joints = machine_inverse(HEAD, MACHINE, [pose]).joints[0]
    spec = ",".join(f"{j:.12f}" for j in joints)
    assert _start_joints(spec, HEAD, MACHINE) == pytest.approx(pose, abs=1e-6)
    path = _program(tmp_path, "start", "G21 G90\nG1 X0 Y0 Z0 A0 B0 F600\nM2\n")
    # (joined with "=": a negative first value would read as an option)
    assert main(["nc", str(path), f"--from-joints={spec}", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["verdict"] == "inside"
    # Legs outside their strokes, non-numbers, or both ways of giving the start: bad input.
    for argv in (
        ["--from-joints", "0,0,300,500,500"],
        ["--from-joints", "0,0,nan,500,500"],
        [f"--from-joints={spec}", "--from", "0,0,0,0,0"],
    ):
        assert main(["nc", str(path), *argv]) == 2
        assert "--from-joints" in capsys.readouterr().err


def test_lines_as_long_as_the_interpreter_reads_keep_their_line(tmp_path: Path) -> None:
    from powerhead.app.external.rs274 import MAX_LINE

    # 252 characters: what rs274 reads; numbering it would make it too long for rs274, so it
    # goes unnumbered after a numbered comment, and its move still carries line 3.
    long = "G1 X10 F600 (" + "c" * (MAX_LINE - 14) + ")"
    assert len(long) == MAX_LINE
    path = _program(tmp_path, "long", f"G21 G90\nG0 X0\n{long}\nG1 Y5\nM2\n")
    res = check_nc_file(path, HEAD)
    assert sorted(set(res.samples.line.tolist())) == [2, 3, 4]
    assert res.samples.world[res.samples.line == 3][-1, 0] == pytest.approx(10.0)
    # One character more is what rs274 refuses: bad input on that line.
    path = _program(tmp_path, "longer", f"G21 G90\nG0 X0\n{long}c\nM2\n")
    with pytest.raises(InputError, match=r"line 3.*Command too long"):
        check_nc_file(path, HEAD)


def test_the_bound_between_samples_holds_on_arcs(tmp_path: Path) -> None:
    # A full circle of radius 10 mm at 1 mm steps: the arc strays from each chord by
    # r(1 - cos(dphi/2)), and no point of the arc between two samples is farther.
    path = _program(tmp_path, "circle", "G21 G90 G61\nG0 X10 Y0\nG2 X10 Y0 I-10 J0 F600\nM2\n")
    res = check_nc_file(path, HEAD)
    on = res.samples.line == 3
    w = res.samples.world[on][:, :2]
    dphi = 2 * math.pi / on.sum()
    assert res.samples.sag_mm == pytest.approx(10 * (1 - math.cos(dphi / 2)), rel=1e-9)
    mid = 0.5 * (w[1:] + w[:-1])
    strays = 10.0 - np.linalg.norm(mid - [0.0, 0.0], axis=1)
    assert strays.max() <= res.samples.sag_mm * (1 + 1e-9)
    assert strays.max() >= 0.99 * res.samples.sag_mm  # the bound is the real one, not loose


def test_feed_per_revolution_follows_the_spindle(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """G95: F mm (or deg) per revolution times the spindle's S rev/min; with the spindle
    stopped LinuxCNC waits forever, so the program is not judged (exit 3), and G95 under G96
    (the speed follows the radius) is not modelled either."""
    text = "G21 G90 G61\nS1200 M3\nG95 G1 X20 F0.5\nG1 A6 F0.1\nG94 G1 X0 A0 F600\nM5\nM2\n"
    res = check_nc_file(_program(tmp_path, "rev", text), HEAD)
    assert not res.unmodelled
    end = {line: res.samples.t[res.samples.line == line][-1] for line in (3, 4)}
    # 20 mm at 600 mm/min and 6 deg at 120 deg/min, each with its ramps (exact stops).
    assert end[3] == pytest.approx(2.0, abs=0.05)
    assert end[4] - end[3] == pytest.approx(3.0, abs=0.05)
    stopped = "G21 G90\nS1200\nG95 G1 X20 F0.5\nG94\nM2\n"
    path = _program(tmp_path, "stopped", stopped)
    res = check_nc_file(path, HEAD)
    assert res.unmodelled == {
        "G95 with the spindle stopped (LinuxCNC waits for the spindle forever)": 3
    }
    assert main(["nc", str(path)]) == 3
    assert "NOT JUDGED" in capsys.readouterr().out
    css = "G21 G90\nG96 D2000 S100 M3\nG1 X10 F100\nG95 G1 X20 F0.5\nG94 G97 S500\nM5\nM2\n"
    res = check_nc_file(_program(tmp_path, "css", css), HEAD)
    assert res.unmodelled == {"G95 under G96 (the spindle speed follows the radius)": 4}


def test_a_missing_interpreter_is_the_machines_set_up_not_bad_input(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from powerhead.exceptions import InputError, ToolMissingError

    monkeypatch.setenv("PATH", str(tmp_path))
    with pytest.raises(ToolMissingError, match="apt-get install") as missing:
        check_nc_file(NC / "arc_xz.ngc")
    assert not isinstance(missing.value, InputError) and missing.value.acts == "setup"
    assert main(["nc", str(NC / "arc_xz.ngc")]) == 4
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("powerhead: set-up error:")
    assert "rs274 is not installed" in err[0]


def _write_syscalls() -> int:
    """This process's write system calls so far, its reaped children's included (Linux)."""
    for entry in Path("/proc/self/io").read_text().splitlines():
        if entry.startswith("syscw:"):
            return int(entry.split()[1])
    raise AssertionError("no syscw in /proc/self/io")


def test_rs274_output_is_buffered_and_unchanged(tmp_path: Path) -> None:
    """The preload library keeps rs274's stdout fully buffered: the same bytes on stdout and
    stderr, a fraction of the write calls (rs274 makes about nine a call unbuffered)."""
    import os
    import subprocess

    from powerhead.app.external.rs274_buffering import buffering_library

    library = buffering_library()
    assert library is not None and library.is_file(), "a C compiler builds the library"
    program = tmp_path / "program.ngc"
    program.write_text(numbered((NC / "helix.ngc").read_text()), encoding="utf-8")
    outputs, writes = [], []
    for preload in (None, str(library)):
        env = {k: v for k, v in os.environ.items() if k != "LD_PRELOAD"}
        env["HOME"] = str(tmp_path)  # its tool table's $HOME/.tool.mmap, not another run's
        if preload:
            env["LD_PRELOAD"] = preload
        before = _write_syscalls()
        with (tmp_path / "out").open("wb") as out, (tmp_path / "err").open("wb") as err:
            code = subprocess.run(
                ["rs274", "-g", str(program)], stdout=out, stderr=err,
                stdin=subprocess.DEVNULL, env=env,
            ).returncode  # fmt: skip
        writes.append(_write_syscalls() - before)
        outputs.append((code, (tmp_path / "out").read_bytes(), (tmp_path / "err").read_bytes()))
    assert outputs[0] == outputs[1]
    assert outputs[0][0] == 0 and b"ARC_FEED" in outputs[0][1] and outputs[0][1].count(b"\n") > 20
    assert writes[1] * 10 < writes[0], writes


def test_program_arrays_and_moves_are_one_program() -> None:
    """The columnar program, its moves (built from its arrays) and the program of those moves
    are the same; calls given one by one give the same program as the adapter's columns."""
    from powerhead.limits.paths.canonical import CanonicalCalls, Program

    for name in ("helix", "offsets", "arc_xz", "tool_length", "inch", "full_turns"):
        calls = interpret(NC / f"{name}.ngc", {1: 0.0, 2: 50.0})
        program = program_from_calls(calls, (1.0, 2.0, 3.0, 4.0, 5.0))
        again = Program.of_moves(program.moves, program.unmodelled, program.units, program.start)
        one_by_one = program_from_calls(list(calls), (1.0, 2.0, 3.0, 4.0, 5.0))
        assert isinstance(calls, CanonicalCalls) and program.count == len(program.moves) > 0
        for other in (again, one_by_one):
            assert other.arrays.keys() == program.arrays.keys()
            for key, value in program.arrays.items():
                np.testing.assert_array_equal(other.arrays[key], value, err_msg=f"{name} {key}")
                assert other.arrays[key].dtype == value.dtype
            assert other.unmodelled == program.unmodelled and other.units == program.units


def test_interpreters_run_side_by_side_each_read_their_own_tool_table(tmp_path: Path) -> None:
    """rs274 maps its tool table to $HOME/.tool.mmap and deletes it at exit: run side by side
    with one HOME, interpreters stop without a message or find another run's table. Each run
    of powerhead's has a HOME of its own, so eight at once each read their own tool length."""
    from concurrent.futures import ThreadPoolExecutor

    path = tmp_path / "tool.ngc"
    path.write_text("T1 M6\nG43 H1\nG1 X1 F100\nM2\n", encoding="utf-8")

    def offset(k: int) -> str:
        calls = interpret(path, {1: 10.0 + k})
        return next(
            t
            for n, t in zip(calls.names, calls.texts, strict=True)
            if n == "USE_TOOL_LENGTH_OFFSET"
        )

    runs = list(range(48))
    with ThreadPoolExecutor(8) as pool:
        offsets = list(pool.map(offset, runs))
    assert offsets == [
        f"0.0000 0.0000 {10.0 + k:.4f}, 0.0000 0.0000 0.0000, 0.0000 0.0000 0.0000" for k in runs
    ]


def test_a_home_of_its_own_is_one_no_other_run_holds(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Runs side by side take different slots of the cache; a slot is free again after its
    run; where the cache cannot be written, a temporary folder that is removed after the run."""
    from powerhead.app.external.rs274_home import private_home

    monkeypatch.setenv("POWERHEAD_CACHE", str(tmp_path / "cache"))
    with private_home() as first, private_home() as second:
        assert first != second and Path(first).is_dir() and Path(second).is_dir()
        assert Path(first).parent == Path(second).parent == tmp_path / "cache" / "rs274-home"
    with private_home() as again:
        assert again == first
    (tmp_path / "not_a_folder").write_text("")
    monkeypatch.setenv("POWERHEAD_CACHE", str(tmp_path / "not_a_folder"))
    with private_home() as fallback:
        assert Path(fallback).is_dir() and "rs274-home" not in fallback
    assert not Path(fallback).exists()


def _long_program(path: Path) -> Path:
    """A raster of 2600 moves, past WARM_UP_BYTES."""
    from powerhead.app.external import nc_check

    body = [
        f"G1 X{50 * math.sin(i / 50):.3f} Y{(i % 200) - 100:.3f} Z{5 * math.cos(i / 30):.3f} "
        f"A{10 * math.sin(i / 400):.3f} B{10 * math.cos(i / 300):.3f}"
        for i in range(2600)
    ]
    path.write_text("\n".join(["G21 G90 F3000", *body, "M2", ""]), encoding="utf-8")
    assert path.stat().st_size >= nc_check.WARM_UP_BYTES
    return path


def test_a_long_program_checks_the_same_with_the_kernels_started_early(tmp_path: Path) -> None:
    """A program past WARM_UP_BYTES starts the compiled kernels while rs274 runs; the result
    is the one the check gives on its own."""
    path = _long_program(tmp_path / "long.ngc")
    result = check_nc_file(path, HEAD, MACHINE)
    alone = check_program(HEAD, MACHINE, program_from_calls(interpret(path)))
    np.testing.assert_array_equal(result.samples.t, alone.samples.t)
    np.testing.assert_array_equal(result.min_margin, alone.min_margin)
    assert result.first_violation == alone.first_violation


def test_a_long_programs_files_are_those_of_children_forked_after_the_check(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """Past WARM_UP_BYTES, ``nc --out`` forks the figure's and the page's children before the
    check (they import while it runs) and hands them their work after it: the folder holds
    the same files as when the children are forked after the check, and its manifest lists
    every file with its digest (it is written after the children end)."""
    import hashlib

    from powerhead.app.external import nc_check
    from powerhead.app.files.beside import Ahead

    path = _long_program(tmp_path / "long.ngc")
    handed: list[str] = []
    start = Ahead.start

    def recorded(self: Ahead, fn: Any, *args: Any) -> None:
        handed.append(fn.__name__)
        start(self, fn, *args)

    monkeypatch.setattr(Ahead, "start", recorded)
    folders = {}
    for how, bytes_ in (("ahead", nc_check.WARM_UP_BYTES), ("after", 10**9)):
        monkeypatch.setattr(nc_check, "WARM_UP_BYTES", bytes_)
        folders[how] = tmp_path / how
        assert main(["nc", str(path), "--out", str(folders[how])]) == 0
        if how == "ahead":
            assert handed == ["_figure", "_page"]
    assert handed == ["_figure", "_page"]  # the short path forks after the check
    capsys.readouterr()
    names = {"legs_and_margins.png", "program.html", "samples.csv", "summary.json"}
    for folder in folders.values():
        files = json.loads((folder / "MANIFEST.json").read_text())["files"]
        assert set(files) == names
        for name, entry in files.items():
            data = (folder / name).read_bytes()
            assert entry["bytes"] == len(data)
            assert entry["sha256"] == hashlib.sha256(data).hexdigest()
    for name in ("legs_and_margins.png", "samples.csv", "summary.json"):
        assert (folders["ahead"] / name).read_bytes() == (folders["after"] / name).read_bytes()
    sizes = {(f / "program.html").stat().st_size for f in folders.values()}
    assert len(sizes) == 1


def test_leg_acceleration_is_right_on_uneven_steps() -> None:
    """Legs moving at a constant 2 m/s² sampled at uneven times (steps from 1e-7 s to 20 ms, as
    at a blend's ends): every acceleration after a move's first two samples reads 2 m/s² (the
    difference of the step speeds over the time between the steps' middles is exact for a
    parabola, to rounding); dividing by the last step alone reads over 100 m/s² here, and
    reported such samples as leaving."""
    from powerhead.limits.paths.machine_kernel import machine_rows

    rng = np.random.default_rng(3)
    steps = rng.choice([1e-7, 2e-5, 1e-3, 0.02], size=400)
    t = np.concatenate([[0.0], np.cumsum(steps)])
    n = t.size
    joints = np.zeros((n, 5))
    joints[:, 2:] = 1e3 * (0.6 + 0.5 * 2.0 * t[:, None] ** 2)  # mm
    limits = np.array([-1.0, 1.0, -1.0, 1.0, 10.0, 2.5])
    smallest, row = np.full(n, np.inf), np.zeros(n, dtype=np.intp)
    col_min, col_at = np.full(10, np.inf), np.zeros(10, dtype=np.intp)
    v, acc = np.empty((n, 3)), np.empty((n, 3))
    machine_rows.py_func(joints, t, np.zeros(n, dtype=np.intp), limits, smallest, row, col_min,
                         col_at, 0, v, acc)  # fmt: skip
    # Exact but for rounding: legs of 600 mm over steps of 1e-7 s leave a few cm/s².
    assert np.allclose(acc[2:], 2.0, rtol=0, atol=0.05), np.abs(acc[2:] - 2.0).max()
    assert col_min[7:].min() > 0.0  # 2 m/s² is inside the 2.5 m/s² limit: no false alarm
    last_step_only = np.diff(v[:, 0])[1:] / np.diff(t)[1:]  # the old rule, for comparison
    assert np.abs(last_step_only).max() > 100.0


def test_a_long_curve_is_drawn_as_the_band_of_its_samples() -> None:
    """Past 4·ENVELOPE_BINS samples the figure draws each bin's smallest and largest sample
    over the bin's time span: every sample lies in the band of its bin, the band's extremes
    are the curve's, its time runs from the first sample to the last, NaN bins stay NaN."""
    from powerhead.app.reports.nc_figure_data import ENVELOPE_BINS, envelope

    rng = np.random.default_rng(3)
    n = 10 * ENVELOPE_BINS + 7
    t = np.cumsum(rng.uniform(0.0, 0.01, n))
    y = np.sin(t * 3.0) + rng.normal(0.0, 0.1, n)
    y[1000:1020] = np.nan  # inside a bin: ignored there
    y[-12:] = np.nan  # the last bin: NaN throughout
    assert envelope(t[: 4 * ENVELOPE_BINS], y[: 4 * ENVELOPE_BINS]) is None
    band = envelope(t, y)
    assert band is not None
    tb, low, high = band
    assert tb[0] == t[0] and tb[-1] == t[-1] and np.all(np.diff(tb) >= 0)
    assert np.nanmin(low) == np.nanmin(y) and np.nanmax(high) == np.nanmax(y)
    starts = np.searchsorted(tb[::2], t, side="right") - 1
    ok = np.isfinite(y)
    assert np.all(low[2 * starts[ok]] <= y[ok]) and np.all(y[ok] <= high[2 * starts[ok]])
    assert np.isnan(low[-1]) and np.isnan(high[-1])


def test_the_guard_stop_nc_predicts_is_the_machine_guard_s_own_rule(tmp_path: Path) -> None:
    """The program check's guard stop, replayed into the machine guard's own step (numba, the
    C core's source) sample by sample: the guard requests its first stop at the very sample
    nc names; the same move at a tenth of the feed is not stopped, nor by the guard."""
    from powerhead.app.cli.commands.nc import verdict_of
    from powerhead.limits.checks.box import OperatingBox
    from powerhead.limits.controller import core_api
    from powerhead.limits.controller.core_files import _tables
    from powerhead.limits.controller.machine_guard_kernel import (
        N_MACHINE_OUT,
        N_MACHINE_STATE,
        OUT_STOP,
        machine_stop_model,
    )
    from powerhead.limits.guard.guard_kernel import N_GUARD_STATE
    from powerhead.limits.guard.limit_guard import GuardConfig

    limits = machine_axis_limits(HEAD, MACHINE)
    tables = _tables(
        HEAD, OperatingBox(), MACHINE, GuardConfig(), 0.0, machine_stop_model(limits.acceleration)
    )

    def first_guard_stop(res: Any) -> int | None:
        st, ms, out = np.zeros(N_GUARD_STATE), np.zeros(N_MACHINE_STATE), np.zeros(N_MACHINE_OUT)
        legs = 1e-3 * res.joints[:, 2:]
        for k in range(res.samples.t.size):
            core_api.powerhead_machine_guard_step(
                tables["p"], tables["g"], tables["mc"], st, ms, float(res.samples.t[k]),
                *legs[k], res.samples.world[k], 1, out,
            )  # fmt: skip
            if out[OUT_STOP] == 1.0:
                return k
        return None

    fast = check_nc_file(NC / "tilt_paper_accepts.ngc")
    assert fast.guard_stop is not None and fast.first_violation is not None
    assert fast.guard_stop["line"] == fast.first_violation["line"] == 6
    assert fast.guard_stop["t"] < fast.first_violation["t"]  # it stops before the limit
    k = first_guard_stop(fast)
    assert k is not None and fast.samples.t[k] == fast.guard_stop["t"]
    # The same line, but slowly near the limit (F30: 0.5°/s of A and B): up to within a tenth
    # of a degree of it, inside, and nothing stops it.
    a, b = -21.654, -44.329  # line 6's end
    near = tmp_path / "near.ngc"
    near.write_text(
        "G21 G90 G94 G61\nG0 X0 Y0 Z218.612 A0 B0\n"
        f"G1 A{0.80 * a:.4f} B{0.80 * b:.4f} F600\nG1 A{0.827 * a:.4f} B{0.827 * b:.4f} F30\nM2\n"
    )
    slow = check_nc_file(near)
    assert slow.first_violation is None and slow.guard_stop is None and verdict_of(slow) == "inside"
    assert 0 < slow.worst["theta3_min"]["margin"] < math.radians(0.1)
    assert first_guard_stop(slow) is None
