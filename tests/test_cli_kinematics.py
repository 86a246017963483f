"""The ik, fk and head commands, in-process through main(argv), with their error paths."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest
from conftest import DATA

from powerhead.app.cli import main
from powerhead.kinematics.inverse import inverse_kinematics
from powerhead.robot import head_file
from powerhead.robot.head import Head


def _run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    status = main(list(argv))
    out, err = capsys.readouterr()
    return status, out, err


def test_ik_json(capsys: pytest.CaptureFixture[str]) -> None:
    status, out, _ = _run(
        capsys, "ik", "--z-tool", "1.1687", "--theta-deg", "30", "--psi-deg", "40", "--json"
    )
    assert status == 0
    data = json.loads(out)
    ref = inverse_kinematics(Head(), z_tool=1.1687, theta=np.radians(30), psi=np.radians(40))
    np.testing.assert_allclose(data["q"], ref.q[0], rtol=0, atol=1e-15)
    np.testing.assert_allclose(data["tool_point"], ref.tool_point[0], rtol=0, atol=1e-15)
    np.testing.assert_allclose(data["platform_center"], ref.platform_center[0], rtol=0, atol=1e-15)
    assert data["tool_point"][2] == pytest.approx(1.1687, abs=1e-12)
    assert data["theta_deg"] == pytest.approx(30.0, abs=1e-12)
    assert data["psi_deg"] == pytest.approx(40.0, abs=1e-12)
    assert data["spin_deg"] == pytest.approx(-40.0, abs=1e-12)


def test_ik_text_and_attitude_form(capsys: pytest.CaptureFixture[str]) -> None:
    status, out, _ = _run(
        capsys, "ik", "--z-platform", "0.7", "--alpha-deg", "10", "--beta-deg", "5"
    )
    assert status == 0
    assert "q1 =" in out and "tool point" in out


def test_fk_json_matches_ik(capsys: pytest.CaptureFixture[str]) -> None:
    ref = inverse_kinematics(Head(), z_platform=0.7, theta=np.radians(25), psi=np.radians(200))
    q = [repr(float(x)) for x in ref.q[0]]
    status, out, _ = _run(capsys, "fk", "--q", *q, "--json")
    assert status == 0
    data = json.loads(out)
    assert data["converged"] is True
    assert data["z_platform"] == pytest.approx(0.7, abs=1e-10)
    assert data["theta_deg"] == pytest.approx(25.0, abs=1e-8)
    assert data["psi_deg"] == pytest.approx(200.0, abs=1e-8)
    np.testing.assert_allclose(data["tool_point"], ref.tool_point[0], rtol=0, atol=1e-10)
    assert data["z_tool"] == pytest.approx(ref.z_tool[0], abs=1e-10)


def test_batch_ik_then_fk(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    poses = tmp_path / "poses.csv"
    poses.write_text("z_tool,theta_deg,psi_deg\n1.1687,30,0\n1.15,10,120\n1.2,0,0\n")
    legs = tmp_path / "legs.csv"
    assert _run(capsys, "ik", "--poses", str(poses), "--out", str(legs))[0] == 0
    header = legs.read_text().splitlines()[0].split(",")
    assert header[:3] == ["z_tool", "theta_deg", "psi_deg"]
    assert {"q1", "q2", "q3", "z_platform"} <= set(header)
    back = tmp_path / "back.csv"
    assert _run(capsys, "fk", "--legs", str(legs), "--out", str(back))[0] == 0
    lines = back.read_text().splitlines()
    cols = lines[0].split(",")
    rows = [dict(zip(cols, ln.split(","), strict=True)) for ln in lines[1:]]
    assert [float(r["z_tool"]) for r in rows] == pytest.approx([1.1687, 1.15, 1.2], abs=1e-10)
    assert [float(r["theta_deg"]) for r in rows] == pytest.approx([30, 10, 0], abs=1e-8)
    assert all(r["converged"] == "1" for r in rows)
    for key in ("x_platform", "y_platform", "x_tool", "y_tool", "psi_deg"):
        assert key in cols


def test_fk_of_paper_experiment(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "o.csv"
    status, _, _ = _run(
        capsys, "fk", "--legs", str(DATA / "paper_table4_experiment_legs.csv"), "--out", str(out)
    )
    assert status == 0
    lines = out.read_text().splitlines()
    assert len(lines) == 24 and lines[0].startswith("t,q1,q2,q3,")


def test_head_template_round_trip(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "h.toml"
    assert _run(capsys, "head", "--out", str(path))[0] == 0
    assert head_file.load(path) == Head()


def _bad_legs(tmp_path: Path, text: str) -> str:
    path = tmp_path / "legs.csv"
    path.write_text(text)
    return str(path)


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["fk", "--q", "0.7", "nan", "0.7"], "'nan' is not a decimal number"),
        (["fk", "--q", "0.7", "0_6269", "0.7"], "'0_6269' is not a decimal number"),
        (["fk", "--q", "-0.7", "0.7", "0.7"], "q1"),
        (["fk", "--q", "0.7", "0.7", "0.95"], "stroke"),
        (["fk", "--q", "0.4", "0.915", "0.915"], "no assembly"),
        (["fk", "--q", "0.7", "0.7"], "expected 3"),
        (["fk", "--legs", "/nonexistent/legs.csv", "--out", "x.csv"], "does not exist"),
        (["ik", "--z-tool", "1.1", "--theta-deg", "95", "--psi-deg", "0"], "theta"),
        (["ik", "--z-tool", "1.1", "--theta-deg", "nan", "--psi-deg", "0"], "not a decimal"),
        (["ik", "--theta-deg", "10", "--psi-deg", "0"], "z-platform"),
        (["ik", "--z-platform", "-0.2", "--theta-deg", "10", "--psi-deg", "0"], "z_platform"),
        (["ik", "--z-platform", "0.7", "--theta-deg", "10"], "both"),
        (
            [
                "ik",
                "--head",
                "/nonexistent.toml",
                "--z-platform",
                "0.7",
                "--theta-deg",
                "1",
                "--psi-deg",
                "0",
            ],
            "cannot be read",
        ),
        (["nosuchcommand"], "invalid choice"),
    ],
)
def test_user_errors_exit_2_with_one_line(
    capsys: pytest.CaptureFixture[str], argv: list[str], needle: str
) -> None:
    status, _out, err = _run(capsys, *argv)
    assert status == 2
    assert err.count("\n") == 1, err
    assert needle in err
    assert "Traceback" not in err


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ("q1,q2\n0.7,0.7\n", "column q3"),
        ("q1,q2,q3\n0.7,nan,0.7\n", "row 1 column q2"),
        ("q1,q2,q3\n0.7,0.7,0.7\n0.7,abc,0.7\n", "row 2 column q2"),
        ("q1,q2,q3\n0.4,0.915,0.915\n", "row 1"),
        ("q1,q2,q3\n", "no data rows"),
    ],
)
def test_bad_legs_file_writes_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], text: str, needle: str
) -> None:
    out = tmp_path / "out.csv"
    status, _, err = _run(capsys, "fk", "--legs", _bad_legs(tmp_path, text), "--out", str(out))
    assert status == 2
    assert needle in err and err.count("\n") == 1
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["legs.csv"]


def test_rows_outside_the_stroke_are_marked_and_the_batch_finishes(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    legs = _bad_legs(tmp_path, "q1,q2,q3\n0.7,0.7,0.7\n0.3,0.7,0.7\n")
    out = tmp_path / "out.csv"
    status, printed, _ = _run(capsys, "fk", "--legs", legs, "--out", str(out))
    assert status == 0 and "1 outside the stroke" in printed
    rows = list(csv.DictReader(out.open()))
    assert [r["converged"] for r in rows] == ["1", "0"]
    assert rows[0]["reason"] == "" and "outside the stroke" in rows[1]["reason"]


def test_unreachable_rows_allowed_on_request(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    legs = _bad_legs(tmp_path, "q1,q2,q3\n0.4,0.915,0.915\n0.7,0.7,0.7\n")
    out = tmp_path / "out.csv"
    assert _run(capsys, "fk", "--legs", legs, "--out", str(out), "--allow-unreachable")[0] == 0
    rows = out.read_text().splitlines()
    conv = rows[0].split(",").index("converged")
    assert [r.split(",")[conv] for r in rows[1:]] == ["0", "1"]


def test_bad_poses_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    poses = tmp_path / "p.csv"
    poses.write_text("z_tool,z_platform,theta_deg,psi_deg\n1,0.6,1,1\n")
    status, _, err = _run(capsys, "ik", "--poses", str(poses), "--out", str(tmp_path / "o.csv"))
    assert status == 2 and "exactly one" in err
