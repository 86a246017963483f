"""Every command on a head that is not the paper's (a ≠ b, other stroke), through --head."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from powerhead.app.cli import main
from powerhead.kinematics.inverse import leg_lengths
from powerhead.limits.checks.box import OperatingBox
from powerhead.limits.checks.certified_check import CertifiedCheck
from powerhead.limits.checks.exact_check import ExactCheck
from powerhead.robot import head_file
from powerhead.robot.head import Head, Limits
from powerhead.robot.urdf_reader import head_from_urdf

OTHER = Head(
    name="other", a=0.24, b=0.26, e=0.50, limits=Limits(q_min=0.42, q_max=0.95, z_tool_max=1.30)
)


@pytest.fixture(scope="module")
def head_path(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("head") / "other.toml"
    head_file.save(OTHER, path)
    return path


def test_kinematics_and_urdf(
    head_path: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    h = ["--head", str(head_path)]
    assert (
        main(["ik", *h, "--z-platform", "0.72", "--theta-deg", "20", "--psi-deg", "45", "--json"])
        == 0
    )
    q = json.loads(capsys.readouterr().out)["q"]
    assert main(["fk", *h, "--q", *map(repr, q), "--json"]) == 0
    back = json.loads(capsys.readouterr().out)
    assert back["z_platform"] == pytest.approx(0.72, abs=1e-10)
    assert back["theta_deg"] == pytest.approx(20.0, abs=1e-8)
    urdf = tmp_path / "other.urdf"
    assert main(["urdf", *h, "--out", str(urdf)]) == 0
    assert head_from_urdf(urdf) == OTHER
    assert main(["validate", "--urdf", str(urdf), "--poses", "30", "--quiet"]) == 0


def test_workspace_thresholds_and_checks(
    head_path: Path,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setenv("POWERHEAD_CACHE", str(tmp_path / "cache"))
    h = ["--head", str(head_path)]
    assert (
        main(["workspace", *h, "--resolution", "coarse", "--out", str(tmp_path / "ws"), "--quiet"])
        == 0
    )
    summary = json.loads((tmp_path / "ws" / "summary.json").read_text())
    assert summary["head"] == "other" and summary["theta_max_dexterous_deg"] > 20
    # A box whose proof takes about 15 s here (0.65-0.78 m and 30° take 75 s).
    box = ["--z-platform-range", "0.68", "0.76", "--theta-max-deg", "25"]
    assert main(["thresholds", *h, *box, "--json"]) == 0
    t = json.loads(capsys.readouterr().out)
    assert t["source"] == "derived" and t["Q_min"] == pytest.approx(
        3 * (0.68**2 + 0.02**2) ** 0.5, abs=1e-9
    )
    inside = ["--q", "0.74", "0.75", "0.76"]
    assert main(["check", *h, *inside, "--method", "exact"]) == 0
    assert main(["check", *h, *box, *inside, "--method", "certified"]) == 0
    # Derived and proven once, then cached: the entry says proven, and the check it holds never
    # accepts what the exact check rejects on this head's poses.
    (entry,) = (tmp_path / "cache").glob("certified_*.json")
    stored = json.loads(entry.read_text())
    assert stored["check"]["certificate"]["proven"] is True
    check = CertifiedCheck.from_dict(stored["check"])
    rng = np.random.default_rng(3)
    n = 200_000
    q = leg_lengths(
        OTHER, rng.uniform(0.6, 0.83, n), np.radians(rng.uniform(0, 35, n)), rng.uniform(0, 7, n)
    )
    exact = ExactCheck(OTHER, OperatingBox(0.68, 0.76, np.radians(25.0))).inside(q)
    accepted = check.inside(q)
    assert not (accepted & ~exact).any() and accepted.sum() > 0.9 * exact.sum()
    assert main(["check", *h, *box, "--q", "0.42", "0.95", "0.95", "--method", "certified"]) == 1
    legs = tmp_path / "legs.csv"
    legs.write_text("t,q1,q2,q3\n0,0.74,0.75,0.76\n0.01,0.7401,0.7501,0.7601\n")
    assert main(["replay", *h, str(legs), "--out", str(tmp_path / "rp"), "--method", "exact"]) == 0
    assert main(["view", *h, "--replay", str(legs), "--html", str(tmp_path / "v.html")]) == 0
