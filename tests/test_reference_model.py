"""The closed-loop URDF, the Pinocchio reference model and the cross-validation."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yourdfpy

from powerhead.app.cli import main
from powerhead.exceptions import ConvergenceError, UrdfError
from powerhead.kinematics.cross_validation import BOUNDS, cross_validate
from powerhead.kinematics.inverse import inverse_kinematics
from powerhead.kinematics.reference import ReferenceModel
from powerhead.robot.head import CollisionSizes, Head, Limits
from powerhead.robot.urdf_reader import head_from_urdf
from powerhead.robot.urdf_writer import urdf_string, write_urdf

ROOT = Path(__file__).resolve().parent.parent
COMMITTED = ROOT / "urdf" / "powerhead.urdf"


@pytest.fixture(scope="module")
def ref() -> ReferenceModel:
    return ReferenceModel.from_head(Head())


def test_committed_urdf_is_fresh() -> None:
    assert COMMITTED.read_text(encoding="utf-8") == urdf_string(Head()), (
        "urdf/powerhead.urdf is stale: run `powerhead urdf --out urdf/powerhead.urdf`"
    )


def test_urdf_loads_in_yourdfpy_and_pinocchio() -> None:
    robot = yourdfpy.URDF.load(str(COMMITTED), load_meshes=False)
    assert robot.validate()
    assert sorted(robot.actuated_joint_names) == sorted(
        ["R1", "R2", "R3", "P1", "P2", "P3", "S1_y", "S1_x", "S1_z"]
    )
    model, collision, _visual = pin.buildModelsFromUrdf(str(COMMITTED))
    assert model.nq == 9
    names = {collision.geometryObjects[i].name.rsplit("_", 1)[0] for i in range(collision.ngeoms)}
    assert {"spindle", "leg1_cylinder", "leg2_rod", "static_platform", "moving_platform"} <= names
    joint = model.joints[model.getJointId("R2")]
    assert model.lowerPositionLimit[joint.idx_q] == pytest.approx(math.radians(-12), abs=1e-15)
    assert model.upperPositionLimit[model.joints[model.getJointId("P3")].idx_q] == 0.915


def test_loop_joints_become_point_anchors(ref: ReferenceModel) -> None:
    assert [loop.name for loop in ref.loops] == ["S2", "S3"]
    assert all(isinstance(c, pin.PointAnchorConstraintModel) for c in ref.constraints)


def test_constraint_jacobian_matches_finite_differences(ref: ReferenceModel) -> None:
    q = ref.home()
    q[ref.idx_r] = [0.01, -0.02, 0.03]
    q[ref.idx_s] = [0.1, 0.2, 0.3]
    ref._update(q)
    err0, jac = ref._loops()
    h = 1e-7
    for k in range(ref.model.nv):
        dq = np.zeros(ref.model.nv)
        dq[k] = h
        ref._update(pin.integrate(ref.model, q, dq))
        np.testing.assert_allclose((ref._loops()[0] - err0) / h, jac[:, k], rtol=0, atol=1e-6)


def test_head_from_urdf_round_trip(tmp_path: Path) -> None:
    assert head_from_urdf(COMMITTED) == Head()
    custom = Head(
        a=0.21,
        b=0.27,
        e=0.5,
        l=0.13,
        name="custom",
        limits=Limits(q_min=0.45, q_max=0.95, alpha_max=0.7, delta_min=0.12),
        collision=CollisionSizes(spindle_radius=0.05, leg_rod_length=0.45),
    )
    path = tmp_path / "custom.urdf"
    assert main(["head", "--out", str(tmp_path / "c.toml")]) == 0
    write_urdf(custom, path)
    assert head_from_urdf(path) == custom


def _edited(tmp_path: Path, old: str, new: str) -> Path:
    text = urdf_string(Head())
    assert old in text
    path = tmp_path / "edited.urdf"
    path.write_text(text.replace(old, new))
    return path


@pytest.mark.parametrize(
    ("old", "new", "match"),
    [
        ('link="platform_anchor3"', 'link="no_such_link"', "unknown link 'no_such_link'"),
        (
            'type="spherical">\n    <link1 link="leg3_rod"',
            'type="revolute">\n    <link1 link="leg3_rod"',
            "type 'revolute' is not supported",
        ),
        ('<link2 link="platform_anchor3"', '<link2 link="leg3_cylinder"', "cannot close"),
    ],
)
def test_bad_urdf_errors(tmp_path: Path, old: str, new: str, match: str) -> None:
    with pytest.raises(UrdfError, match=match):
        head_from_urdf(_edited(tmp_path, old, new))


def test_urdf_without_loop_joints(tmp_path: Path) -> None:
    text = urdf_string(Head())
    start, end = text.index("  <loop_joint"), text.rindex("</loop_joint>") + len("</loop_joint>\n")
    path = tmp_path / "open.urdf"
    path.write_text(text[:start] + text[end:])
    with pytest.raises(UrdfError, match="no <loop_joint>"):
        head_from_urdf(path)


def test_fixed_loop_joint_is_read_but_not_a_3rps_head(tmp_path: Path) -> None:
    path = _edited(tmp_path, 'name="S3" type="spherical"', 'name="S3" type="fixed"')
    with pytest.raises(UrdfError, match="spherical"):
        head_from_urdf(path)


def test_reference_ik_finds_parasitic_motion(ref: ReferenceModel) -> None:
    z, theta, psi = 0.7, math.radians(35), math.radians(20)
    sol = ref.inverse(z, theta, psi)
    a = Head().a
    assert sol.residual <= 1e-12
    # x and y of O' were not imposed; they must come out as Eq. (6).
    assert sol.platform_center[0] == pytest.approx(
        a / 2 * math.sin(2 * psi) * (1 - math.cos(theta)), abs=1e-12
    )
    assert sol.platform_center[1] == pytest.approx(
        a / 2 * math.cos(2 * psi) * (1 - math.cos(theta)), abs=1e-12
    )
    spin = math.atan2(sol.static_R_platform[2, 0], sol.static_R_platform[2, 1])
    assert spin == pytest.approx(-psi, abs=1e-12)


def test_reference_fk_raises_when_loops_cannot_close(ref: ReferenceModel) -> None:
    with pytest.raises(ConvergenceError) as info:
        ref.forward(np.array([0.4, 0.915, 0.915]))
    assert info.value.residual > 1e-3


def test_cross_validation_1000_poses(ref: ReferenceModel) -> None:
    result = cross_validate(ref, n_poses=1000, seed=1)
    assert result.n_poses == 1000
    assert result.failures() == [], result
    assert result.max_err_q_m <= 1e-9 and result.max_err_joint_angles_rad <= 1e-8
    assert result.max_err_yourdfpy_m <= 1e-12 and result.max_loop_gap_yourdfpy_m <= 1e-12


def test_cross_validation_catches_a_wrong_model() -> None:
    # The URDF of one head judged against the analytic model of another (e off by 10 µm).
    good = Head()
    wrong = Head(e=good.e + 1e-5)
    ref = ReferenceModel(urdf_string(good), wrong, ReferenceModel.from_head(good).loops)
    result = cross_validate(ref, n_poses=20, seed=3)
    assert "max_err_tool_m" in result.failures()
    assert "max_err_q_m" not in result.failures()


def test_analytic_joint_angles_equal_reference_at_a_tilted_pose(ref: ReferenceModel) -> None:
    sol = ref.inverse(0.65, math.radians(40), math.radians(123))
    ana = inverse_kinematics(Head(), z_platform=0.65, theta=math.radians(40), psi=math.radians(123))
    np.testing.assert_allclose(sol.theta_i, ana.theta_i[0], rtol=0, atol=1e-8)
    np.testing.assert_allclose(sol.alpha_i, ana.alpha_i[0], rtol=0, atol=1e-8)
    np.testing.assert_allclose(sol.beta_i, ana.beta_i[0], rtol=0, atol=1e-8)


def test_validate_and_urdf_cli(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "h.urdf"
    assert main(["urdf", "--out", str(out)]) == 0
    assert out.read_text() == COMMITTED.read_text()
    capsys.readouterr()
    assert main(["validate", "--poses", "50", "--json", "--quiet"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["n_poses"] == 50 and data["passed"] is True
    for key in (
        "max_err_q_m",
        "max_err_platform_m",
        "max_err_tool_m",
        "max_err_rot",
        "max_err_joint_angles_rad",
        "max_err_yourdfpy_m",
    ):
        assert 0.0 <= data[key] <= BOUNDS[key]
    assert main(["validate", "--urdf", str(out), "--poses", "5", "--quiet"]) == 0
    bad = _edited(tmp_path, 'link="platform_anchor3"', 'link="nowhere"')
    assert main(["validate", "--urdf", str(bad), "--poses", "5"]) == 2
    assert "unknown link" in capsys.readouterr().err
