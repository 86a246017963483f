"""The head as built: its Newton IK and FK against the drawing's closed forms (1e-12 m) and
against Pinocchio and yourdfpy on its own URDF, δ_i against Coal, its head file and URDF, its
exact check, and the commands that take it."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from powerhead.app.cli import main
from powerhead.calibration.parameters import leaned
from powerhead.collision.coal_distance import CoalDelta
from powerhead.constraints.margins import margins_of
from powerhead.exceptions import HeadDescriptionError
from powerhead.kinematics import as_built_model as abm
from powerhead.kinematics.cross_validation import BOUNDS, cross_validate
from powerhead.kinematics.inverse import inverse_kinematics
from powerhead.kinematics.reference import ReferenceModel
from powerhead.limits.checks.as_built_check import AsBuiltExactCheck
from powerhead.limits.checks.box import OperatingBox
from powerhead.limits.checks.exact_check import ExactCheck
from powerhead.robot import head_file
from powerhead.robot.as_built import AsBuiltHead, JointGeometry, as_built, drawing_joints
from powerhead.robot.head import Head
from powerhead.robot.urdf_writer import urdf_string

FIELDS = (
    "q",
    "z_platform",
    "z_tool",
    "theta",
    "psi",
    "leg_axes",
    "a_points",
    "b_points",
    "platform_center",
    "static_R_platform",
    "tool_axis",
    "tool_point",
    "theta_i",
    "alpha_i",
    "beta_i",
)


def _rows(m: np.ndarray) -> tuple[tuple[float, float, float], ...]:
    return tuple((float(x), float(y), float(z)) for x, y, z in m)


def built(seed: int, size: float = 5e-4, turn: float = 2e-3) -> AsBuiltHead:
    """The paper's head with every joint moved by up to ``size`` m and every axis leant by up to
    ``turn`` rad."""
    head = Head()
    rng = np.random.default_rng(seed)
    b, n, a, _, p, w = drawing_joints(head).arrays()
    side = np.cross(n, [0.0, 0.0, 1.0])
    up = np.cross(side, n)
    joints = JointGeometry(
        static_B=_rows(b + rng.uniform(-size, size, (3, 3))),  # type: ignore[arg-type]
        static_n=_rows(leaned(n, side, up, *rng.uniform(-turn, turn, (2, 3)))),  # type: ignore[arg-type]
        platform_A=_rows(a + rng.uniform(-size, size, (3, 3))),  # type: ignore[arg-type]
        leg_offset=tuple(float(x) for x in rng.uniform(-3e-4, 3e-4, 3)),  # type: ignore[arg-type]
        platform_P=tuple(float(x) for x in p + rng.uniform(-size, size, 3)),  # type: ignore[arg-type]
        platform_w=tuple(  # type: ignore[arg-type]
            float(x)
            for x in leaned(
                w[None], np.eye(3)[:1], np.eye(3)[1:2], *rng.uniform(-turn, turn, (2, 1))
            )[0]
        ),
    )
    return AsBuiltHead(head, joints)


def poses(n: int, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    return (
        rng.uniform(0.55, 0.80, n),
        np.radians(rng.uniform(0.0, 40.0, n)),
        rng.uniform(0.0, 2.0 * math.pi, n),
    )


def test_the_drawing_through_the_general_path_is_the_closed_form() -> None:
    """The Newton IK and FK of the drawing's joints give Eq. (1)-(9) to 1e-12 m (and rad)."""
    head = Head()
    asb = as_built(head)
    z, th, ps = poses(3000, 1)
    pose = abm.inverse_pose(asb, z_platform=z, theta=th, psi=ps)
    assert pose.converged.all()
    general = abm.solution_of(asb, pose)
    closed = inverse_kinematics(head, z_platform=z, theta=th, psi=ps)
    for name in FIELDS:
        err = np.abs(getattr(general, name) - getattr(closed, name)).max()
        assert err <= 1e-12, (name, err)
    fk = abm.forward_pose(asb, closed.q)
    assert fk.converged.all()
    assert np.abs(fk.tool_point - closed.tool_point).max() <= 1e-12
    assert np.abs(fk.static_R_platform - closed.static_R_platform).max() <= 1e-12


def test_the_newton_ik_solves_from_far_and_meets_the_closed_form() -> None:
    """Started 5 mm and 2° away from the closed form, the drawing's Newton IK converges to it."""
    head = Head()
    asb = as_built(head)
    z, th, ps = poses(500, 2)
    closed = inverse_kinematics(head, z_platform=z, theta=th, psi=ps)
    turn = abm.rotation_exp(np.full((500, 3), math.radians(2.0) / math.sqrt(3.0)))

    def rows(legs: abm.LegState, p: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        f, jf = abm.plane_rows(asb, legs)
        g, jg = abm.length_rows(legs, closed.q)
        return np.concatenate([f, g], axis=1), np.concatenate([jf, jg], axis=1)

    out = abm._newton(
        asb, closed.tool_point + 5e-3, turn @ closed.static_R_platform, rows, np.ones(6), 1e-12
    )
    assert out.converged.all()
    assert np.abs(out.tool_point - closed.tool_point).max() <= 1e-12


@pytest.mark.parametrize("seed", [3, 4])
def test_as_built_kinematics_match_pinocchio_and_yourdfpy(seed: int) -> None:
    """IK, FK, joint angles and the URDF chain of a head as built against Pinocchio's
    constrained solvers and yourdfpy, on its own URDF, to the cross-validation's bounds."""
    asb = built(seed)
    ref = ReferenceModel.from_as_built(asb)
    result = cross_validate(ref, 12, seed)
    assert result.passed, result
    assert result.max_err_q_m <= 1e-12 and result.max_err_tool_m <= 1e-12
    assert set(BOUNDS) <= set(vars(result))


def test_the_as_built_ik_is_no_drawing() -> None:
    """The head as built really differs: its legs at a pose are not the drawing's (tenths of a
    mm), so a test that compares them can fail."""
    asb = built(5)
    z, th, ps = poses(50, 5)
    general = abm.inverse_solution(asb, z_platform=z, theta=th, psi=ps)
    closed = inverse_kinematics(asb.head, z_platform=z, theta=th, psi=ps)
    gap = np.abs(general.q - closed.q).max()
    assert 1e-5 < gap < 5e-3


def test_as_built_delta_matches_coal() -> None:
    """δ_i of the margins (segment to segment) against Coal's capsules placed by Pinocchio on
    the as-built URDF."""
    asb = built(6)
    ref = ReferenceModel.from_as_built(asb)
    coal_delta = CoalDelta(ref)
    z, th, ps = poses(15, 6)
    sol = abm.inverse_solution(asb, z_platform=z, theta=th, psi=ps)
    margins = margins_of(asb.head, sol)
    for k in range(15):
        config = ref.inverse_tool(float(sol.z_tool[k]), float(th[k]), float(ps[k])).configuration
        delta = coal_delta.delta(config)
        ours = margins.values[18:21, k] + asb.head.limits.delta_min
        assert np.abs(delta - ours).max() <= 1e-9


def test_forward_kinematics_of_readings_adds_the_offsets() -> None:
    asb = built(7)
    z, th, ps = poses(40, 7)
    sol = abm.inverse_solution(asb, z_platform=z, theta=th, psi=ps)
    rho = abm.leg_readings(asb, sol)
    assert np.allclose(rho + np.array(asb.joints.leg_offset), sol.q, rtol=0.0, atol=1e-15)
    fk = abm.forward_pose(asb, rho)
    assert fk.converged.all()
    assert np.abs(fk.tool_point - sol.tool_point).max() <= 1e-12


def test_unreachable_readings_are_not_converged() -> None:
    asb = built(8)
    fk = abm.forward_pose(asb, [[0.5, 0.9, 2.5], [0.7, 0.7, 0.7]])
    assert not fk.converged[0] and fk.converged[1]


def test_head_file_round_trip_and_refusals(tmp_path) -> None:  # type: ignore[no-untyped-def]
    asb = built(9)
    text = head_file.dumps(asb.head, None, asb.joints)
    assert head_file.loads_as_built(text) == asb
    path = tmp_path / "built.toml"
    head_file.save(asb.head, path, None, asb.joints)
    assert head_file.load_as_built(path) == asb
    with pytest.raises(HeadDescriptionError, match="head as built"):
        head_file.load(path)
    with pytest.raises(HeadDescriptionError, match="joints"):
        head_file.loads(text)
    # A drawing's file is its own head as built.
    plain = head_file.dumps(Head())
    assert head_file.loads_as_built(plain).is_drawing()
    bad = text.replace("static_n = [[", "static_n = [[2.0, ", 1)
    with pytest.raises(HeadDescriptionError, match=r"joints\.static_n\[0\]"):
        head_file.loads_as_built(bad)
    far = text.replace("leg_offset = [", "leg_offset = [0.2, ", 1).replace(", 0.2, ", ", ", 1)
    with pytest.raises(HeadDescriptionError):
        head_file.loads_as_built(far)


def test_joint_geometry_refuses_what_is_no_head() -> None:
    head = Head()
    d = drawing_joints(head)
    with pytest.raises(HeadDescriptionError, match="unit vector"):
        JointGeometry(d.static_B, ((1.0, 0.1, 0.0), *d.static_n[1:]), d.platform_A)  # type: ignore[arg-type]
    with pytest.raises(HeadDescriptionError, match="finite"):
        JointGeometry(((math.nan, 0.0, 0.0), *d.static_B[1:]), d.static_n, d.platform_A)  # type: ignore[arg-type]
    moved = ((0.0, -0.35, 0.0), *d.static_B[1:])
    with pytest.raises(HeadDescriptionError, match=r"at most 0\.05 m"):
        AsBuiltHead(head, JointGeometry(moved, d.static_n, d.platform_A, platform_P=(0, 0, head.e)))  # type: ignore[arg-type]


def test_as_built_urdf_keeps_the_geometry_and_the_drawing_is_unchanged() -> None:
    asb = built(10)
    text = urdf_string(asb.head, joints=asb.joints)
    assert "<joints " in text and repr(asb.joints.static_B[1][0]) in text
    assert urdf_string(Head()) == urdf_string(Head(), joints=None)
    assert "<joints " not in urdf_string(Head())


def test_as_built_exact_check_is_the_exact_check_on_the_drawing() -> None:
    """On the drawing's joints, the as-built check decides as the compiled exact check and its
    margins agree to 1e-9 (m, rad)."""
    head = Head()
    rng = np.random.default_rng(11)
    q = rng.uniform(0.45, 0.9, (800, 3))
    ours = AsBuiltExactCheck(as_built(head))
    theirs = ExactCheck(head)
    assert (ours.inside(q) == theirs.inside(q)).all()
    assert ours.inside(q).any() and not ours.inside(q).all()
    m1, m2 = ours.margins(q), theirs.margins(q)
    both = m1.converged & m2.converged
    np.testing.assert_allclose(m1.values[:, both], m2.values[:, both], rtol=0.0, atol=1e-9)
    assert not ours.inside([[math.nan, 0.6, 0.6]])[0]


def test_as_built_exact_check_judges_the_head_as_built() -> None:
    """Readings of feasible poses of the head as built are inside, their margins those of its
    IK; the drawing's check on the same readings disagrees somewhere near the limits."""
    asb = built(12)
    z, th, ps = poses(2000, 12)
    sol = abm.inverse_solution(asb, z_platform=z, theta=th, psi=ps)
    truth = margins_of(asb.head, sol)
    rho = abm.leg_readings(asb, sol)
    check = AsBuiltExactCheck(asb)
    m = check.margins(rho)
    assert np.abs(m.values[:22] - truth.values).max() <= 1e-9
    assert (check.inside(rho) == truth.feasible()).all()
    assert truth.feasible().any()
    result = check.evaluate(*rho[0])
    assert result.converged and result.inside == bool(truth.feasible()[0])


def test_commands_take_the_head_as_built(tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    asb = built(13)
    path = tmp_path / "built.toml"
    head_file.save(asb.head, path, None, asb.joints)
    sol = abm.inverse_solution(
        asb, z_tool=np.array([1.1687]), theta=np.array([0.3]), psi=np.array([0.5])
    )
    rho = abm.leg_readings(asb, sol)[0]
    assert (
        main(
            [
                "ik",
                "--head",
                str(path),
                "--z-tool",
                "1.1687",
                "--theta-deg",
                str(math.degrees(0.3)),
                "--psi-deg",
                str(math.degrees(0.5)),
                "--json",
            ]
        )
        == 0
    )
    out = capsys.readouterr().out
    assert f"{float(rho[0])!r}"[:10] in out and '"as_built": true' in out
    assert main(["fk", "--head", str(path), "--q", *map(repr, rho.tolist()), "--json"]) == 0
    fk = json.loads(capsys.readouterr().out)
    assert abs(fk["z_tool"] - 1.1687) <= 1e-12 and fk["converged"]
    verdict = main(["check", "--head", str(path), "--q", *map(repr, rho.tolist())])
    assert verdict == (0 if margins_of(asb.head, sol).feasible()[0] else 1)
    capsys.readouterr()
    assert (
        main(["check", "--head", str(path), "--q", *map(repr, rho.tolist()), "--method", "paper"])
        == 2
    )
    assert "takes --method exact or certified" in capsys.readouterr().err
    assert main(["urdf", "--head", str(path), "--out", str(tmp_path / "b.urdf")]) == 0
    assert "<joints " in (tmp_path / "b.urdf").read_text(encoding="utf-8")
    ws_dir = tmp_path / "ws"
    assert main(["workspace", "--head", str(path), "--resolution", "coarse", "--quiet",
                 "--out", str(ws_dir)]) == 0  # fmt: skip
    assert json.loads((ws_dir / "summary.json").read_text())["as_built"] is True
    assert (ws_dir / "envelope.stl").is_file() and not (ws_dir / "table2_leg_sum.png").exists()
    assert main(["validate", "--head", str(path), "--poses", "5", "--quiet"]) == 0
    assert "PASSED" in capsys.readouterr().out
    copy = tmp_path / "copy.toml"
    assert main(["head", "--head", str(path), "--out", str(copy)]) == 0
    assert head_file.load_as_built(copy) == asb


def _readings(asb: AsBuiltHead, n: int, seed: int) -> np.ndarray:
    """Readings of random poses, random readings over the stroke, pairs bisected to within
    1e-10 m of the exact check's boundary, and NaN rows."""
    rng = np.random.default_rng(seed)
    z, th, ps = poses(n, seed)
    rho = abm.leg_readings(asb, abm.inverse_solution(asb, z_platform=z, theta=th, psi=ps))
    lim = asb.head.limits
    rand = rng.uniform(lim.q_min - 0.01, lim.q_max + 0.01, (n, 3))
    check = AsBuiltExactCheck(asb)
    both = np.vstack([rho, rand])
    ins = check.margins(both).inside
    a, b = both[ins][: n // 4], both[~ins][: n // 4]
    m = min(len(a), len(b))
    a, b = a[:m], b[:m]
    for _ in range(32):
        mid = 0.5 * (a + b)
        now = check.margins(mid).inside
        a = np.where(now[:, None], mid, a)
        b = np.where(now[:, None], b, mid)
    nan = np.array([[math.nan, 0.6, 0.6], [0.6, math.inf, 0.6], [0.6, 0.6, -1.0]])
    return np.vstack([both, a, b, nan])


def test_compiled_as_built_check_is_the_numpy_reference() -> None:
    """The kernel (the C export's source) against the numpy reference: margins to 1e-9 (m,
    rad), the same FK failures, the same decisions wherever no margin is within 1e-9 of 0."""
    asb = built(14)
    check = AsBuiltExactCheck(asb)
    rho = _readings(asb, 1500, 14)
    inside, values = check.compiled_margins(rho)
    ref = check.margins(rho)
    solved = np.isfinite(values[0])
    assert (solved == ref.converged).all()
    np.testing.assert_allclose(values[:, solved], ref.values[:, solved], rtol=0.0, atol=1e-9)
    near = np.any(np.abs(np.nan_to_num(ref.values, nan=1.0)) < 1e-9, axis=0)
    assert (inside == ref.inside)[~near].all()
    assert inside.any() and not inside.all()
    assert not inside[-3:].any()


def test_as_built_c_export_decides_as_python(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """export-check --lang c of a head as built, built with gcc -std=c99, decides as the
    compiled Python on random readings and on readings within 1e-10 m of its boundary; Structured
    Text, JSON and the certified check are refused."""
    from conftest import compile_c_check, run_c_check

    from powerhead.limits.controller.core_files import as_built_check_c

    asb = built(15)
    check = AsBuiltExactCheck(asb)
    rho = _readings(asb, 1500, 15)
    exe = compile_c_check(tmp_path, as_built_check_c(asb), "powerhead_check_as_built")
    got = run_c_check(exe, rho)
    want = check.inside(rho)
    assert (got == want).all(), int((got != want).sum())
    assert want.any() and not want.all()
    path = tmp_path / "built.toml"
    head_file.save(asb.head, path, None, asb.joints)
    out = tmp_path / "check.c"
    assert (
        main(
            [
                "export-check",
                "--head",
                str(path),
                "--lang",
                "c",
                "--method",
                "exact",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    assert "powerhead_check_as_built" in out.read_text(encoding="utf-8")
    base = ["export-check", "--head", str(path), "--out", str(out)]
    st_out = tmp_path / "as_built.st"
    st = ["export-check", "--head", str(path), "--out", str(st_out), "--lang", "st"]
    assert main([*st, "--method", "exact"]) == 0  # decided as Python: tests/test_st_exports.py
    assert "FUNCTION powerhead_as_built_check_as_built : DINT" in st_out.read_text("utf-8")
    assert main([*st, "--method", "paper"]) == 2
    assert main([*base, "--lang", "json", "--method", "exact"]) == 2
    assert main([*base, "--lang", "c", "--method", "certified"]) == 2


def test_a_negative_length_has_no_pose() -> None:
    """|L|² = q² holds for −q too: a reading whose length is negative is not solved."""
    asb = built(17)
    fk = abm.forward_pose(asb, [[0.6, 0.6, -1.0], [0.6, 0.6, 1e-300 - 2e-4]])
    assert not fk.converged.any()
    assert not AsBuiltExactCheck(asb).margins([[0.6, 0.6, -1.0]]).converged[0]


def test_as_built_urdf_reads_back_exactly_and_validates(tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    """The as-built URDF's paired reader gives the head as built back bit for bit; the
    drawing's reader refuses it rather than misread it; validate --urdf runs on it."""
    from powerhead.exceptions import UrdfError
    from powerhead.robot.urdf_reader import as_built_from_urdf, head_from_urdf
    from powerhead.robot.urdf_writer import write_urdf

    asb = built(18)
    path = tmp_path / "built.urdf"
    write_urdf(asb.head, path, joints=asb.joints)
    assert as_built_from_urdf(path) == asb
    with pytest.raises(UrdfError, match="as_built_from_urdf"):
        head_from_urdf(path)
    plain = tmp_path / "plain.urdf"
    write_urdf(Head(), plain)
    assert as_built_from_urdf(plain) == as_built(Head())
    assert main(["validate", "--urdf", str(path), "--poses", "4", "--quiet"]) == 0
    assert "PASSED" in capsys.readouterr().out
    broken = path.read_text(encoding="utf-8").replace('platform_w="', 'platform_w="1 2 ', 1)
    path.write_text(broken, encoding="utf-8")
    with pytest.raises(UrdfError, match="platform_w"):
        as_built_from_urdf(path)


def test_the_workspace_of_a_head_as_built() -> None:
    """On the drawing's joints the general path finds the drawing's workspace (the same grid
    decisions and z range, boundary θ within the tolerance, the volume to 1e-6). A head as built
    gets its own: at its boundary points Pinocchio's IK on its URDF puts the tool where the
    workspace does (1e-9 m), and the binding limit, by the reference's joint values, is met
    there (within 1e-5 of it, never past it by more than 1e-6)."""
    from powerhead.constraints.margins import MARGIN_NAMES
    from powerhead.workspace.boundary_search import compute_workspace, dexterous_volume

    head = Head()
    drawing = compute_workspace(head, "coarse")
    general = compute_workspace(as_built(head), "coarse")
    assert np.array_equal(drawing.feasible_grid, general.feasible_grid)
    assert np.abs(drawing.z - general.z).max() <= 1e-12
    assert np.abs(drawing.boundary_theta - general.boundary_theta).max() <= 2e-6
    assert abs(general.volume_tool / drawing.volume_tool - 1.0) <= 1e-6
    assert abs(dexterous_volume(general) / dexterous_volume(drawing) - 1.0) <= 1e-6

    asb = built(14)
    ws = compute_workspace(asb, "coarse")
    assert ws.as_built is asb and 0.0 < abs(ws.volume_tool / drawing.volume_tool - 1.0) < 0.05
    lim = head.limits
    ref = ReferenceModel.from_as_built(asb)
    rng = np.random.default_rng(14)
    checked = 0
    for k in rng.permutation(ws.boundary_theta.size):
        name = MARGIN_NAMES[int(ws.boundary_binding[k])]
        if name.startswith("delta"):  # the reference gives the joints' values, not δ
            continue
        z, th, ps = ws.boundary_z[k], ws.boundary_theta[k], ws.boundary_psi[k]
        tool = ws.model.tool_points(np.array([z]), np.array([th]), np.array([ps]))[0]
        sol = ref.inverse_tool(float(tool[2]), float(th), float(ps))  # P's height, axis w(θ, ψ)
        assert np.abs(tool - sol.tool_point).max() <= 1e-9
        ref_margin = {
            "q{}_min": sol.q - lim.q_min,
            "q{}_max": lim.q_max - sol.q,
            "theta{}_min": sol.theta_i - lim.theta_i_min,
            "theta{}_max": lim.theta_i_max - sol.theta_i,
            "alpha{}": lim.alpha_max - np.abs(sol.alpha_i),
            "beta{}": lim.beta_max - np.abs(sol.beta_i),
        }
        by_name = {f.format(i + 1): float(v[i]) for f, v in ref_margin.items() for i in range(3)}
        by_name["z_tool"] = lim.z_tool_max - float(sol.tool_point[2])
        assert -1e-6 <= by_name[name] <= 1e-5, (name, by_name[name])
        checked += 1
        if checked == 25:
            break
    assert checked == 25


def test_the_drawings_checks_measured_on_the_head_as_built(tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    """evaluate on a head as built: on the drawing's own joints it counts what evaluate counts
    on the drawing; on a head with build errors the drawing's exact check lets poses through
    that break a limit of the real head (its worst false accept, re-solved by the head as
    built's IK, is outside by the margin reported), and the command says so."""
    from powerhead.limits.checks.box import OperatingBox
    from powerhead.limits.checks.evaluation import evaluate, evaluate_as_built
    from powerhead.limits.checks.paper_check import PaperCheck

    head, box = Head(), OperatingBox()
    checks = {"paper": PaperCheck.for_head(head, box), "drawing's exact": ExactCheck(head, box)}
    same = evaluate_as_built(as_built(head), checks, box, n=20_000, seed=4, repeat=1)
    want = evaluate(head, checks, box, n=20_000, seed=4, repeat=1)
    keys = ("true_accepts", "false_accepts", "true_rejects", "false_rejects")
    assert same["feasible_samples"] == want["feasible_samples"] > 1000
    for name in checks:
        assert [same[name][k] for k in keys] == [want[name][k] for k in keys], name
    assert same["drawing's exact"]["false_accepts"] == same["drawing's exact"]["false_rejects"] == 0

    asb = built(13, size=1e-3, turn=3e-3)
    path = tmp_path / "built.toml"
    head_file.save(asb.head, path, None, asb.joints)
    assert main(["evaluate", "--head", str(path), "--samples", "20000", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["as_built"]["drawn"] == 20_000 and report["samples"] > 19_000
    wrong = report["drawing's exact"]
    assert wrong["false_accepts"] > 0, wrong
    worst = wrong["worst_false_accept"]
    sol = abm.inverse_solution(
        asb,
        z_platform=np.array([worst["z_platform"]]),
        theta=np.radians([worst["theta_deg"]]),
        psi=np.radians([worst["psi_deg"]]),
    )
    margins = margins_of(asb.head, sol).as_dict()
    assert worst["margin"] < 0.0
    assert margins[worst["constraint"]][0] == pytest.approx(worst["margin"], abs=1e-9)
    np.testing.assert_allclose(abm.leg_readings(asb, sol)[0], worst["q"], rtol=0, atol=1e-9)
    assert main(["evaluate", "--head", str(path), "--samples", "20000"]) == 0
    text = capsys.readouterr().out
    assert "the head as built:" in text and "VERDICT: on the head as built, the drawing's" in text


def test_the_report_of_a_head_as_built(tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    """report --head on a head as built: its URDF reads back with its joints, its
    cross-validation passes, its workspace and evaluation are those of the head as built, its
    C export compiles and decides as the Python check, and the summary says what protects it."""
    import shutil
    import subprocess

    from powerhead.limits.checks.evaluation import evaluate_as_built
    from powerhead.limits.checks.paper_check import PaperCheck
    from powerhead.limits.stores.check_store import certified_check_for
    from powerhead.robot.urdf_reader import as_built_from_urdf

    asb = built(13, size=1e-3, turn=3e-3)
    path = tmp_path / "built.toml"
    head_file.save(asb.head, path, None, asb.joints)
    out = tmp_path / "report"
    argv = ["report", "--head", str(path), "--out", str(out), "--samples", "20000",
            "--resolution", "coarse", "--quiet"]  # fmt: skip
    assert main(argv) == 0
    printed = capsys.readouterr().out
    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    assert summary["as_built"] and summary["cross_validation_passed"]
    assert set(summary["cross_validation"]) == {
        "Newton IK and FK vs Pinocchio and yourdfpy",
        "delta vs Coal",
    }
    assert as_built_from_urdf(out / "head.urdf").joints == asb.joints
    ws = json.loads((out / "workspace" / "summary.json").read_text(encoding="utf-8"))
    assert ws["as_built"] and summary["workspace"]["volume_tool_m3"] == ws["volume_tool_m3"]
    box = OperatingBox()
    want = evaluate_as_built(
        asb,
        {
            "paper": PaperCheck.for_head(asb.head, box),
            "certified": certified_check_for(asb.head, box),
            "drawing's exact": ExactCheck(asb.head, box),
        },
        box,
        n=20_000,
        seed=0,
        repeat=1,
    )
    for name in ("paper", "certified", "drawing's exact"):
        for key in ("false_accepts", "false_rejects", "true_accepts"):
            assert summary["evaluation"][name][key] == want[name][key], (name, key)
    own = summary["evaluation"]["certified (as built)"]
    assert own["false_accepts"] == 0 and own["true_accepts"] > 1000
    assert "The head as built's own checks protect it" in printed
    md = (out / "summary.md").read_text(encoding="utf-8")
    html_page = (out / "index.html").read_text(encoding="utf-8")
    for label, file in summary["files"].items():
        assert (out / file).is_file(), label
        assert f"({file})" in md and f'href="{file}"' in html_page
    if shutil.which("gcc"):
        harness = tmp_path / "main.c"
        readings = abm.leg_readings(
            asb, abm.inverse_solution(asb, z_platform=np.array([0.7, 0.7]),
                                      theta=np.radians([10.0, 46.0]), psi=np.zeros(2)),
        )  # fmt: skip
        calls = " ".join(
            f'printf("%d", powerhead_check_as_built({a!r}, {b!r}, {c!r}));'
            for a, b, c in readings.tolist()
        )
        harness.write_text(
            f"#include <stdio.h>\nint powerhead_check_as_built(double, double, double);\n"
            f"int main(void) {{ {calls} return 0; }}\n",
            encoding="utf-8",
        )
        exe = tmp_path / "check"
        subprocess.run(
            ["gcc", "-std=c99", "-O2", "-o", str(exe), str(harness),
             str(out / "controller" / "check_exact_as_built.c"), "-lm"],
            check=True, capture_output=True,
        )  # fmt: skip
        got = subprocess.run([str(exe)], check=True, capture_output=True, text=True).stdout
        expected = AsBuiltExactCheck(asb, box).inside(readings)
        assert got == "".join("1" if x else "0" for x in expected) and got in ("10", "11", "01")


def test_an_evaluation_with_no_pose_of_the_head_as_built_is_refused(monkeypatch) -> None:  # type: ignore[no-untyped-def]
    """When the head as built's IK takes none of the poses drawn, the evaluation says so
    (InputError) rather than divide by zero or report on nothing."""
    import dataclasses

    from powerhead.exceptions import InputError
    from powerhead.limits.checks import evaluation
    from powerhead.limits.checks.box import OperatingBox

    real = abm.inverse_pose

    def none_solve(*args, **kw):  # type: ignore[no-untyped-def]
        pose = real(*args, **kw)
        return dataclasses.replace(pose, converged=np.zeros_like(pose.converged))

    monkeypatch.setattr(abm, "inverse_pose", none_solve)
    with pytest.raises(InputError, match="takes none of the 1000 poses"):
        evaluation.evaluate_as_built(built(3), {}, OperatingBox(), n=1000, repeat=1)
