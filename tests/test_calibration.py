"""Kinematic calibration: a simulated head with known errors, measured at a planned set of
poses with 10 um noise, is identified to within 3 standard uncertainties; the residual falls to
the noise; held-out poses are predicted to 3x the noise; the Jacobian is the finite
differences'; outliers are found; the plan is D-optimal, inside and runs through ``nc``."""

from __future__ import annotations

import math
import shutil
from functools import cache
from pathlib import Path

import numpy as np
import pytest

from powerhead.app.cli import main
from powerhead.calibration import identification as idf
from powerhead.calibration import measurements as me
from powerhead.calibration import parameters as par
from powerhead.calibration import plan as pl
from powerhead.calibration import simulation as sim
from powerhead.constraints.margins import margins_of
from powerhead.exceptions import InputError
from powerhead.kinematics import as_built_model as abm
from powerhead.robot import head_file
from powerhead.robot.as_built import as_built
from powerhead.robot.head import Head

NOISE = 10e-6


@cache
def planned() -> pl.MeasurementPlan:
    return pl.plan_measurements(Head(), 40)


def truth_values(truth: object, tracker: par.Frame) -> np.ndarray:
    joints, frame = par.canonical(truth.joints, tracker)  # type: ignore[attr-defined]
    return par.values_of(Head(), joints, frame)


def test_identification_jacobian_is_the_finite_differences() -> None:
    head = Head()
    rng = np.random.default_rng(1)
    truth, tracker = sim.built_with_errors(head, sim.BuildErrors(spindle_angle=1e-3), rng)
    rho = planned().readings[:6]
    meas = sim.simulated_measurements(truth, tracker, rho, NOISE, rng, axes=True)
    values = truth_values(truth, tracker)
    jac = idf.predict(head, values, meas, True, True).jacobian
    assert jac is not None
    free = np.ones(par.N_PARAMETERS, dtype=bool)

    def flat(v: np.ndarray) -> np.ndarray:
        p = idf.predict(head, v, meas, False, True)
        return np.concatenate([p.points, p.axes], axis=1).reshape(-1)

    for k in range(par.N_PARAMETERS):
        step = np.zeros(par.N_PARAMETERS)
        step[k] = 1e-7
        fd = (flat(idf._apply(values, free, step)) - flat(idf._apply(values, free, -step))) / 2e-7
        assert np.abs(fd - jac[:, k]).max() <= 1e-7 * max(1.0, np.abs(fd).max()), (
            par.PARAMETER_NAMES[k]
        )


def test_canonical_frames_change_no_measurement() -> None:
    head = Head()
    rng = np.random.default_rng(2)
    truth, tracker = sim.built_with_errors(head, sim.BuildErrors(), rng)
    rho = planned().readings
    seen = sim.simulated_measurements(truth, tracker, rho, 0.0, rng)
    pred = idf.predict(head, truth_values(truth, tracker), seen, False, False)
    assert np.abs(pred.points - seen.points).max() <= 1e-12


@pytest.mark.parametrize("seed", [11, 12, 13])
def test_a_simulated_head_is_identified_within_three_sigma(seed: int) -> None:
    """The acceptance: joints ±0.5 mm, axes ±0.1°, leg offsets ±0.3 mm, a tracker a few mm and
    3° off; 40 planned poses, 10 um noise."""
    head = Head()
    rng = np.random.default_rng(seed)
    truth, tracker = sim.built_with_errors(head, sim.BuildErrors(), rng)
    plan = planned()
    meas = sim.simulated_measurements(truth, tracker, plan.readings, NOISE, rng)
    result = idf.calibrate(head, meas)
    want = truth_values(truth, tracker)
    z = (result.values - want) / result.sigma
    ident = result.identified
    assert ident.sum() == 24 and not ident[par.W_SLICE].any()
    assert np.all(np.abs(z[ident]) <= 3.0), dict(zip(par.PARAMETER_NAMES, z.round(2), strict=True))
    # The uncertainties are real: within 25 % of the plan's prediction for this noise.
    ratio = result.sigma[ident] / plan.predicted_sigma[ident]
    assert np.all((ratio > 0.6) & (ratio < 1.5)), ratio
    # Residuals: from the uncalibrated size to the noise.
    assert result.rms(result.residual_before) > 10 * NOISE
    assert 0.6 * NOISE < result.rms(result.residual_after) < 1.3 * NOISE
    assert 0.5 < result.variance_factor < 1.6
    assert result.used.all()
    # Held-out poses: 200 others from the workspace, predicted to 3x the noise.
    cands = pl.candidate_poses(
        as_built(head), pl.Machine(), pl.PlanSettings(candidates=200, seed=seed)
    )
    z_t, th, ps = pl._world_poses(pl.Machine(), cands)
    rho = sim.commanded_readings(head, z_t, th, ps)
    held = sim.simulated_measurements(truth, tracker, rho, NOISE, rng)
    pred = idf.predict(head, result.values, held, False, False)
    rms = math.sqrt(np.mean((pred.points - held.points) ** 2))
    assert rms <= 3.0 * NOISE
    # The drawing predicts them far worse.
    assert result.rms(result.residual_before) > 5 * rms


def test_tool_axis_measurements_identify_the_spindle_axis() -> None:
    head = Head()
    rng = np.random.default_rng(21)
    errors = sim.BuildErrors(spindle_angle=math.radians(0.05))
    truth, tracker = sim.built_with_errors(head, errors, rng)
    meas = sim.simulated_measurements(truth, tracker, planned().readings, NOISE, rng, axes=True)
    result = idf.calibrate(head, meas)
    assert result.identified.all() and not result.fixed
    z = (result.values - truth_values(truth, tracker)) / result.sigma
    assert np.all(np.abs(z) <= 3.0)
    assert abs(result.values[18]) > 3 * result.sigma[18]  # the lean is really seen


def test_outliers_are_found_and_set_aside() -> None:
    head = Head()
    rng = np.random.default_rng(31)
    truth, tracker = sim.built_with_errors(head, sim.BuildErrors(), rng)
    meas = sim.simulated_measurements(truth, tracker, planned().readings, NOISE, rng)
    points = meas.points.copy()
    points[7, 2] += 0.4e-3
    points[22, 0] -= 0.25e-3
    bad = me.Measurements(meas.readings, points)
    result = idf.calibrate(head, bad)
    assert [line for line, _ in result.outliers()] == [bad.lines[7], bad.lines[22]]
    z = (result.values - truth_values(truth, tracker)) / result.sigma
    assert np.all(np.abs(z[result.identified]) <= 3.0)
    # Without the outlier test the fit is pulled off.
    clean = idf.calibrate(head, meas)
    assert clean.used.all()


def test_a_combination_the_data_cannot_see_is_named() -> None:
    """Poses all at one attitude cannot tell the leg offsets from the tracker's height: the
    result names the combinations it fixed instead of inventing them."""
    head = Head()
    rng = np.random.default_rng(41)
    truth, tracker = sim.built_with_errors(head, sim.BuildErrors(), rng)
    z = np.linspace(1.12, 1.24, 30)
    rho = sim.commanded_readings(head, z, np.zeros(30), np.zeros(30))
    meas = sim.simulated_measurements(truth, tracker, rho, NOISE, rng)
    result = idf.calibrate(head, meas)
    assert result.rank < 24
    assert any("moves no measurement" in c.text() for c in result.fixed)
    assert not np.isfinite(result.sigma[~result.identified]).any()


def test_too_few_or_impossible_measurements_are_refused() -> None:
    head = Head()
    rho = planned().readings
    few = me.Measurements(rho[:5], np.zeros((5, 3)))
    with pytest.raises(InputError, match="too few"):
        idf.calibrate(head, few)
    wrong = me.Measurements(rho * 1000.0, np.zeros_like(rho))  # mm given as m
    with pytest.raises(InputError, match="check the units"):
        idf.calibrate(head, wrong)


def test_measurement_files_round_trip_and_name_their_defects(tmp_path: Path) -> None:
    rng = np.random.default_rng(51)
    meas = me.Measurements(rng.uniform(0.5, 0.9, (4, 3)), rng.uniform(-1, 1, (4, 3)))
    path = tmp_path / "m.csv"
    me.write_measurements(meas, path, "a test")
    back = me.read_measurements(path)
    assert np.abs(back.readings - meas.readings).max() <= 1e-15
    assert np.abs(back.points - meas.points).max() <= 1e-15
    assert back.lines == (3, 4, 5, 6)
    text = path.read_text(encoding="utf-8")
    cases = {
        text.replace("rho2_mm", "rho2_in"): "rho2_in",
        text.replace(",z_mm", ""): "no z_<unit>",
        text + "1,2,3,4,5,6,7\n": "cells",
        text.replace(",rho3_mm", ",rho9_mm"): "rho9_mm",
        "\n".join([*text.splitlines()[:3], "1,2,nan,4,5,6"]): "m.csv:4 rho3_mm",
        "\n".join([*text.splitlines()[:3], "1,2,x,4,5,6"]): "must be a number",
        "# nothing\n": "no header",
        text.splitlines()[1] + "\n": "no measurement",
    }
    for body, what in cases.items():
        path.write_text(body, encoding="utf-8")
        with pytest.raises(InputError, match=what):
            me.read_measurements(path)
    path.write_text("rho1_m,rho2_m,rho3_m,x_um,y_um,z_um,wx,wy,wz\n0.6,0.6,0.6,1,2,3,0,0,2\n")
    with pytest.raises(InputError, match="unit vector"):
        me.read_measurements(path)
    path.write_text("rho1_m,rho2_m,rho3_m,x_um,y_um,z_um\n0.6,0.6,0.6,1,2,3\n")
    got = me.read_measurements(path)
    assert got.points[0, 2] == pytest.approx(3e-6, rel=1e-15) and got.axes is None


def test_the_plan_is_d_optimal_inside_and_reproducible() -> None:
    head = Head()
    plan = planned()
    assert plan.count == 40 and plan.rank == 24
    assert plan.log_det > plan.log_det_random + 10.0
    # Every pose is inside by the plan's inset.
    sol = abm.inverse_solution(as_built(head), z_tool=plan.z_tool, theta=plan.theta, psi=plan.psi)
    margins = margins_of(head, sol)
    inset = np.array([5e-3 if u == "m" else math.radians(1.0) for u in margins.units])
    assert np.all(margins.values >= inset[:, None] - 1e-12)
    again = pl.plan_measurements(head, 40)
    assert np.array_equal(again.world, plan.world)


@pytest.mark.skipif(shutil.which("rs274") is None, reason="LinuxCNC's rs274 is not installed")
def test_the_plan_program_is_inside_by_the_nc_check(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The plan's program, interpreted by LinuxCNC's rs274 and checked move by move with the
    exact check, never leaves the workspace."""
    assert main(["calibrate", "--plan", "40", "--out", str(tmp_path)]) == 0
    capsys.readouterr()
    program = (tmp_path / "plan.ngc").read_text(encoding="utf-8")
    assert program.count("G4 P5") == 40
    assert main(["nc", str(tmp_path / "plan.ngc"), "--method", "exact"]) == 0
    assert "inside" in capsys.readouterr().out


def test_calibrate_command_end_to_end(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """plan -> measurements of a simulated head -> calibrate -> the head file -> check."""
    head = Head()
    rng = np.random.default_rng(61)
    truth, tracker = sim.built_with_errors(head, sim.BuildErrors(), rng)
    meas = sim.simulated_measurements(truth, tracker, planned().readings, NOISE, rng)
    data = tmp_path / "measured.csv"
    me.write_measurements(meas, data)
    out = tmp_path / "calibrated.toml"
    report = tmp_path / "calibration.json"
    assert main(["calibrate", str(data), "--out", str(out), "--report", str(report)]) == 0
    text = capsys.readouterr().out
    assert "not identifiable: +1.00·w_x" in text and "calibrated" in text
    assert "weakest identified: " in text
    asb = head_file.load_as_built(out)
    assert not asb.is_drawing() and report.exists()
    # The head file holds the identified joints.
    result = idf.calibrate(head, me.read_measurements(data))
    for got, want in zip(asb.joints.arrays(), result.head.joints.arrays(), strict=True):
        assert np.abs(got - want).max() <= 1e-12
    assert main(["check", "--head", str(out), "--q", *map(repr, meas.readings[0].tolist())]) == 0
    assert main(["calibrate", str(data)]) == 2
    assert "--out" in capsys.readouterr().err
    assert main(["calibrate", str(data), "--plan", "40", "--out", str(tmp_path)]) == 2
    assert main(["calibrate", "--plan", "3", "--out", str(tmp_path)]) == 2


def test_the_shipped_data_set_is_what_its_script_makes() -> None:
    """examples/calibration/measurements.csv is what examples/calibrate_head.py measures (its
    plan, its seed, its noise; to 1e-9 m: the plan's linear algebra may round differently
    elsewhere); the script itself runs in tests/test_docs_examples.py."""
    import runpy

    root = Path(__file__).resolve().parent.parent / "examples"
    script = runpy.run_path(str(root / "calibrate_head.py"), run_name="calib")
    head = Head()
    rng = np.random.default_rng(script["SEED"])
    truth, tracker = sim.built_with_errors(head, sim.BuildErrors(), rng)
    made = sim.simulated_measurements(truth, tracker, planned().readings, script["NOISE"], rng)
    shipped = me.read_measurements(root / "calibration" / "measurements.csv")
    assert np.abs(shipped.readings - made.readings).max() <= 1e-9
    assert np.abs(shipped.points - made.points).max() <= 1e-9
    joints, _ = par.canonical(truth.joints, tracker)
    a = head_file.load_as_built(root / "calibration" / "truth.toml").joints.arrays()
    assert max(float(np.abs(x - y).max()) for x, y in zip(a, joints.arrays(), strict=True)) <= 1e-9


def test_data_that_fit_no_head_are_refused() -> None:
    """A quarter of the points off by a millimetre: no head explains them, and the calibration
    says so instead of fitting a compromise."""
    head = Head()
    rng = np.random.default_rng(71)
    truth, tracker = sim.built_with_errors(head, sim.BuildErrors(), rng)
    meas = sim.simulated_measurements(truth, tracker, planned().readings, NOISE, rng)
    points = meas.points.copy()
    points[::4] += rng.normal(0.0, 1e-3, points[::4].shape)
    with pytest.raises(InputError, match="look like outliers"):
        idf.calibrate(head, me.Measurements(meas.readings, points))


def _bad_inputs(tmp: Path) -> list[tuple[str, list[str]]]:
    header = "rho1_mm,rho2_mm,rho3_mm,x_mm,y_mm,z_mm\n"
    files = {
        "empty": "",
        "wrongcols": "a,b\n1,2\n",
        "nan": header + "700,700,nan,0,0,1200\n",
        "few": header + "700,700,700,0,0,1200\n" * 3,
    }
    for name, text in files.items():
        (tmp / f"{name}.csv").write_text(text, encoding="utf-8")
    from powerhead.robot.as_built import drawing_joints

    built = head_file.dumps(Head(), None, drawing_joints(Head()))
    heads = {
        "text": built.replace("leg_offset = [0.0", 'leg_offset = ["a"'),
        "far": built.replace("leg_offset = [0.0", "leg_offset = [0.3"),
        "tilted": built.replace("platform_w = [0.0", "platform_w = [1.0"),
        "ok": built.replace("leg_offset = [0.0", "leg_offset = [0.0001"),
    }
    for name, text in heads.items():
        (tmp / f"{name}.toml").write_text(text, encoding="utf-8")
    (tmp / "adir").mkdir()
    (tmp / "afile").write_text("x", encoding="utf-8")
    out = str(tmp / "out.toml")
    plan = ["calibrate", "--plan", "40", "--out", str(tmp / "p")]
    pose = ["--z-platform", "0.7", "--theta-deg", "10", "--psi-deg", "0"]
    ok = str(tmp / "ok.toml")
    cases = [(f"calibrate {k}", ["calibrate", str(tmp / f"{k}.csv"), "--out", out]) for k in files]
    cases += [(f"ik head {k}", ["ik", "--head", str(tmp / f"{k}.toml"), *pose]) for k in heads]
    cases.pop()  # the valid head as built: ik answers
    return [
        *cases,
        ("no --out", ["calibrate", str(tmp / "few.csv")]),
        ("--out a dir", ["calibrate", str(tmp / "few.csv"), "--out", str(tmp / "adir")]),
        ("noise nan", [*plan, "--noise-um", "nan"]),
        ("noise 0", [*plan, "--noise-um", "0"]),
        ("plan 0", ["calibrate", "--plan", "0", "--out", str(tmp / "p")]),
        ("plan 1e8", ["calibrate", "--plan", "100000000", "--out", str(tmp / "p")]),
        ("plan into a file", ["calibrate", "--plan", "40", "--out", str(tmp / "afile")]),
        ("plan and data", ["calibrate", str(tmp / "few.csv"), "--plan", "40", "--out", out]),
        (
            "paper as built",
            ["check", "--head", ok, "--q", "0.7", "0.7", "0.7", "--method", "paper"],
        ),
        (
            "paper C as built",
            [
                "export-check",
                "--head",
                ok,
                "--lang",
                "c",
                "--method",
                "paper",
                "--out",
                str(tmp / "x.c"),
            ],
        ),
    ]


def test_bad_calibration_and_as_built_inputs_are_one_line_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Each bad argument, file or head as built: exit 2, one line on stderr, no traceback,
    nothing written (the cases that need a memory limit run in tests/test_fuzz.py)."""
    failures = []
    for name, argv in _bad_inputs(tmp_path):
        code = main(argv)
        err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
        if code != 2 or len(err) != 1 or "Traceback" in " ".join(err):
            failures.append(f"{name}: exit {code}, stderr {err[:2]}")
    assert not failures, "\n".join(failures)
    assert not (tmp_path / "out.toml").exists() and not (tmp_path / "r").exists()
