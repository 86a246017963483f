"""Limit protection: thresholds, the three checks, the certificate, evaluation."""

from __future__ import annotations

import json
from dataclasses import replace
from importlib import resources
from pathlib import Path

import numpy as np
import pytest

from powerhead.app.cli import main
from powerhead.app.files.paper_tables import read_paper_table
from powerhead.kinematics.inverse import leg_lengths
from powerhead.limits.certificate.fit import FitSettings, fit_check, sample_boundary, settings_for
from powerhead.limits.certificate.proof import prove
from powerhead.limits.checks.box import PAPER_BOX, OperatingBox
from powerhead.limits.checks.certified_check import CertifiedCheck
from powerhead.limits.checks.evaluation import evaluate
from powerhead.limits.checks.exact_check import ExactCheck
from powerhead.limits.checks.paper_check import PaperCheck
from powerhead.limits.checks.thresholds import PAPER_THRESHOLDS, derive_thresholds
from powerhead.limits.stores.check_store import SHIPPED, certified_check_for, stored_form
from powerhead.robot.head import Head
from powerhead.workspace.boundary_search import compute_workspace


@pytest.fixture(scope="module")
def certified() -> CertifiedCheck:
    return certified_check_for(Head())


def _samples(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    z = rng.uniform(0.35, 0.95, n)
    th = np.radians(rng.uniform(0, 70, n))
    ps = rng.uniform(0, 2 * np.pi, n)
    return leg_lengths(Head(), z, th, ps)


def _near_boundary(n_per: int = 3, seed: int = 4) -> np.ndarray:
    """Legs of poses within ±0.5° of the workspace boundary along θ rays."""
    ws = compute_workspace(Head(), "coarse")
    rng = np.random.default_rng(seed)
    z = np.repeat(ws.boundary_z, n_per)
    ps = np.repeat(ws.boundary_psi, n_per)
    th = np.repeat(ws.boundary_theta, n_per) + np.radians(rng.uniform(-0.5, 0.5, z.size))
    return leg_lengths(Head(), z, np.clip(th, 0, None), ps)


def test_paper_thresholds_derived_within_2e6() -> None:
    t = derive_thresholds(Head(), PAPER_BOX)
    assert abs(t.Q_min - 1.872000) <= 2e-6
    assert abs(t.Q_max - 2.267824) <= 2e-6
    assert abs(t.Qp_max - 0.272134) <= 2e-6
    # The paper's fits, re-made from the model: within the paper's own coarse-table error.
    assert t.eq26_slope_per_deg == pytest.approx(PAPER_THRESHOLDS.eq26_slope_per_deg, abs=2e-5)
    assert t.eq25_slope == pytest.approx(PAPER_THRESHOLDS.eq25_slope, abs=1e-4)


def test_thresholds_cli_json(capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["thresholds", "--z-platform-range", "0.624", "0.754", "--theta-max-deg", "39", "--json"]
    assert main(argv) == 0
    data = json.loads(capsys.readouterr().out)
    assert abs(data["Q_min"] - 1.872) <= 2e-6 and abs(data["Q_max"] - 2.267824) <= 2e-6
    assert abs(data["Qp_max"] - 0.272134) <= 2e-6


def test_paper_check_is_the_papers(certified: CertifiedCheck) -> None:
    check = PaperCheck.for_head(Head())
    assert check.thresholds == PAPER_THRESHOLDS
    q = _samples(20_000, 1)
    total = q.sum(axis=1)
    diff = np.abs(q - np.roll(q, 1, axis=1)).max(axis=1)
    expected = (total >= 1.872) & (total <= 2.267824) & (diff <= 0.272134)
    assert (check.inside(q) == expected).all()
    assert all(
        check.evaluate(*row).inside == e for row, e in zip(q[:2000], expected[:2000], strict=True)
    )
    assert not check.evaluate(float("nan"), 0.7, 0.7).inside
    # Another head gets derived thresholds.
    other = PaperCheck.for_head(Head(a=0.24, b=0.24))
    assert other.thresholds.source == "derived"


def test_exact_check_experiment_and_bad_input() -> None:
    t4 = read_paper_table("table4")
    q = np.stack([t4["q1"], t4["q2"], t4["q3"]], axis=1)
    exact = ExactCheck(Head())
    assert exact.inside(q).all()
    res = exact.inside(
        np.array([[np.nan, 0.7, 0.7], [0.4, 0.915, 0.915], [0.7, 0.7, 1.2], [0.7, 0.7, 0.7]])
    )
    assert res.tolist() == [False, False, False, True]
    boxed = ExactCheck(Head(), PAPER_BOX)
    assert not boxed.evaluate(0.45, 0.45, 0.45).inside  # feasible, but below the box


def test_certified_never_accepts_what_exact_rejects(certified: CertifiedCheck) -> None:
    q = np.vstack([_samples(300_000, 2), _near_boundary()])
    exact = ExactCheck(Head()).inside(q)
    cert = certified.inside(q)
    assert not (cert & ~exact).any()
    # It accepts most of the workspace: false rejects are reported, not hidden. The measured
    # false-reject rate is 5.3 % (docs/limit_protection.md); 85 % leaves room for this sample.
    assert (cert & exact).sum() > 0.85 * exact.sum()


def test_certified_scalar_equals_vector(certified: CertifiedCheck) -> None:
    q = np.vstack([_samples(60_000, 3), [[np.nan, 0.7, 0.7], [0.7, 0.7, 0.7]]])
    vec = certified.inside(q)
    assert [certified.evaluate(*row).inside for row in q] == vec.tolist()


def _shipped(name: str) -> CertifiedCheck:
    text = resources.files("powerhead").joinpath("data", SHIPPED[name]).read_text()
    return CertifiedCheck.from_dict(json.loads(text)["check"])


def test_shipped_box_check_is_the_current_fit() -> None:
    # As the whole-workspace check: its proof takes over two minutes here
    # (tests/regenerate_shipped.py redoes it; tests/test_cli_other_head.py and the check store's
    # test prove checks in the suite), so here the shipped tables must be what the current fit
    # makes, and the certificate must say proven.
    shipped = _shipped("paper_box")
    cert = shipped.certificate
    assert cert["proven"] is True and cert["attempt"] == 1 and cert["repaired_samples"] == 0
    settings = settings_for(PAPER_BOX)
    boundary = sample_boundary(Head(), ExactCheck(Head(), PAPER_BOX), settings)
    assert fit_check(Head(), boundary, cert["slack_m"], settings.outer_envelope) == shipped
    assert json.loads(json.dumps(stored_form(shipped, Head(), PAPER_BOX)))["check"]["outer"] == [
        list(c) for c in shipped.outer
    ]


def test_shipped_whole_workspace_check_is_the_current_fit() -> None:
    # Its proof takes minutes (tests/regenerate_shipped.py redoes it): here the shipped tables
    # must be what the current fit makes, on the first try, and the certificate must say proven.
    shipped = _shipped("whole")
    cert = shipped.certificate
    assert cert["proven"] is True and cert["attempt"] == 1 and cert["repaired_samples"] == 0
    box = OperatingBox()
    boundary = sample_boundary(Head(), ExactCheck(Head(), box), settings_for(box))
    assert fit_check(Head(), boundary, cert["slack_m"]) == shipped


def test_proof_fails_for_a_check_that_is_too_generous() -> None:
    # The box check with its outer table raised by 1 mm: the proof must find unsafe cells and
    # refuse, and what it leaves open holds poses the generous check wrongly accepts.
    good = certified_check_for(Head(), PAPER_BOX)
    bad = replace(good, outer=tuple(tuple(x + 0.001 for x in row) for row in good.outer))
    summary = prove(Head(), bad, PAPER_BOX, FitSettings(max_cells=3_000_000))  # 5 s, not 30
    assert summary["proven"] is False and summary["unsettled"] > 0
    cells, _ = summary["unsettled_cells"]
    q = leg_lengths(Head(), cells[:, 0], cells[:, 1], cells[:, 2])
    assert (bad.inside(q) & ~ExactCheck(Head(), PAPER_BOX).inside(q)).any()


def test_last_resort_proves_a_smaller_check_where_the_fit_crosses_the_boundary(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """A deliberately hard case at small size: a fit made to cross the workspace boundary by
    2 mm in four table cells, so that no proof of it can succeed. The derivation's last resort
    empties the table cells where the proof is stuck and proves the smaller check: it accepts
    a subset of the crossing check, none of the poses that check wrongly accepted, no pose
    outside on 2·10⁵ draws, gives up a stated few per cent of the fit's rays, and says so."""
    import dataclasses
    import math

    from powerhead.exceptions import CertificationError, MemoryStopped
    from powerhead.limits.certificate import proof
    from powerhead.limits.checks.evaluation import draw

    head = Head()
    box = OperatingBox(z_min=0.68, z_max=0.76, theta_max=math.radians(25))
    fit = dataclasses.replace(settings_for(box), max_tries=1, max_cells=3_000_000)
    real = proof.fit_check

    def crossing(head_, bd, slack, envelope=False):  # type: ignore[no-untyped-def]
        across = (np.abs(bd.u - 0.5 * bd.n_s) < 2) & (bd.v < 2)
        return real(head_, bd, np.where(across, -0.002, slack), envelope)

    monkeypatch.setattr(proof, "fit_check", crossing)
    exact = ExactCheck(head, box)
    bd = sample_boundary(head, exact, fit)
    wide = crossing(head, bd, np.full(bd.u.size, fit.slack), fit.outer_envelope)
    first = prove(head, wide, box, fit)
    assert first["proven"] is False
    cells, _ = first["unsettled_cells"]
    # Bounded memory: the work list stops at its bound of open cells (plus one split chunk's
    # growth), and the resident-memory limit stops the proof itself.
    monkeypatch.setattr(proof, "MAX_OPEN_CELLS", 3000)
    monkeypatch.setattr(proof, "PROOF_CHUNK", 1000)
    capped = prove(head, wide, box, fit)
    assert capped["stopped_by"] == "memory" and capped["unsettled"] <= 3000 + 1000
    assert 3000 < capped["peak_open_cells"] <= 3000 + 1000 < first["peak_open_cells"]
    monkeypatch.undo()
    monkeypatch.setattr(proof, "fit_check", crossing)
    with pytest.raises(MemoryStopped, match="past the derivation's memory limit of 64 MB"):
        prove(head, wide, box, dataclasses.replace(fit, max_memory_mb=64.0))
    stuck = leg_lengths(head, cells[:, 0], cells[:, 1], cells[:, 2])
    wrong = wide.inside(stuck) & ~exact.inside(stuck)
    assert wrong.any()  # the crossing check does accept poses outside

    # A try that meets a false accept stops there: the first of two stops at a centre the
    # crossing fit accepts and the exact check rejects, well before the full try's cells.
    early = prove(head, wide, box, fit, stop_at_counterexample=True)
    assert early["stopped_by"] == "counterexample" and early["counterexamples"] > 0
    assert early["cells_checked"] < first["cells_checked"]
    centres, _ = early["counterexample_cells"]
    legs = leg_lengths(head, centres[:, 0], centres[:, 1], centres[:, 2])
    assert (wide.inside(legs) & ~exact.inside(legs)).all()

    # Tries that stop at a false accept do not count as the fit's tries (here at most two of
    # them): two such, then the fit's two tries, the last of which runs to its end for the
    # last resort.
    monkeypatch.setattr(proof, "MAX_EARLY_STOPS", 2)
    check = proof.derive_certified_check(head, box, dataclasses.replace(fit, max_tries=2))
    tries = check.certificate["tries"]
    assert [t.get("stopped_by") for t in tries][:2] == ["counterexample"] * 2
    assert len(tries) == 4 and all(t["stopped_by"] != "counterexample" for t in tries[2:])
    last = check.certificate["last_resort"]
    assert check.certificate["proven"] is True
    assert 100.0 < check.certificate["peak_resident_mb"] <= fit.max_memory_mb
    assert 1 <= last["emptied_table_cells"] < 0.05 * last["table_cells"]
    assert 0.0 < last["feasible_rays_given_up"] < 0.05

    # A repair that leaves the very same cells open is not repeated: with the slack kept as
    # it was, the second full try ends as the first, and the last resort follows at once
    # (one try fewer than the three the fit allows).
    monkeypatch.setattr(proof, "_repair_slack", lambda head_, check_, bd_, slack, at: slack)
    again = proof.derive_certified_check(head, box, dataclasses.replace(fit, max_tries=3))
    tries = again.certificate["tries"]
    assert len(tries) == 4 and tries[2]["unsettled"] == tries[3]["unsettled"], tries
    assert all(t["peak_open_cells"] >= t["unsettled"] for t in tries)
    assert "left the same cells open" in again.certificate["last_resort"]["why"]
    assert again.certificate["proven"] is True
    assert "smaller set (last resort)" in check.describe()
    from powerhead.limits.controller.core_files import certified_check_c, certified_check_st

    for text in (certified_check_c(check), certified_check_st(check)):
        assert f"Protected set: {check.describe()}." in text  # the exported files say it too
    assert not (check.inside(stuck) & wrong).any()
    q = draw(head, 200_000, seed=11).q
    inside = check.inside(q)
    assert not (inside & ~exact.inside(q)).any()
    assert not (inside & ~wide.inside(q)).any() and inside.sum() > 0.9 * wide.inside(q).sum()
    with pytest.raises(CertificationError, match="limit of 3000000 cells"):
        proof.derive_certified_check(head, box, dataclasses.replace(fit, last_resort=False))


def test_evaluation_reports_paper_false_accepts(certified: CertifiedCheck) -> None:
    head = Head()
    report = evaluate(
        head,
        {"paper": PaperCheck.for_head(head), "certified": certified},
        OperatingBox(),
        n=50_000,
        seed=7,
        repeat=1,
    )
    assert report["certified"]["false_accepts"] == 0
    paper = report["paper"]
    assert paper["false_accepts"] > 0
    worst = paper["worst_false_accept"]
    assert worst["margin"] < 0 and worst["constraint"]
    assert paper["max_theta_accepted_deg"] > 39.0  # a favourable ψ lets θ past the box
    for name in ("paper", "certified"):
        for key in ("false_accepts", "false_rejects", "max_theta_accepted_deg", "samples_per_s"):
            assert key in report[name]


def test_check_cli(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["check", "--q", "0.6269", "0.8121", "0.8123", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["inside"] is True and data["method"] == "exact" and "delta1" in data["margins"]
    assert main(["check", "--q", "0.4", "0.915", "0.915", "--method", "certified"]) == 1
    assert main(["check", "--q", "nan", "0.7", "0.7"]) == 2
    legs = tmp_path / "legs.csv"
    legs.write_text("q1,q2,q3\n0.6269,0.8121,0.8123\n0.4,0.915,0.915\n")
    out = tmp_path / "out.csv"
    capsys.readouterr()
    assert main(["check", "--legs", str(legs), "--out", str(out), "--method", "paper"]) == 0
    rows = out.read_text().splitlines()
    assert rows[0].endswith(",inside") and rows[1].endswith(",1") and rows[2].endswith(",0")


def test_compiled_exact_kernel_equals_numpy() -> None:
    exact = ExactCheck(Head(), PAPER_BOX)
    q = np.vstack(
        [_samples(100_000, 9), _near_boundary(2, 5), [[np.nan, 0.7, 0.7], [0.4, 0.915, 0.915]]]
    )
    numpy_result = exact.margins(q)
    assert (exact.inside(q) == numpy_result.inside).all()
    for i in [*range(0, 2000, 97), len(q) - 2, len(q) - 1]:
        result = exact.evaluate(*q[i])
        assert result.converged == bool(numpy_result.converged[i])
        assert result.inside == bool(numpy_result.inside[i])
        if result.converged:
            np.testing.assert_allclose(
                list(result.margins.values()), numpy_result.values[:, i], rtol=0, atol=1e-12
            )
            assert abs(result.pose["z_platform"] - numpy_result.z_platform[i]) <= 1e-12
            assert abs(result.pose["theta"] - numpy_result.theta[i]) <= 1e-12
        else:
            assert result.margins == {} and not result.inside


def test_evaluation_in_blocks_is_the_whole_evaluation(monkeypatch: pytest.MonkeyPatch) -> None:
    """Memory stays O(block): the margins of the evaluation's samples are taken in blocks, and
    blocks of 3001 give exactly what one block gives (counts, rates, the worst false accept)."""
    from powerhead.limits.checks import evaluation

    head, box = Head(), OperatingBox()
    checks = {"paper": PaperCheck.for_head(head, box)}

    def stable(report: dict) -> dict:  # type: ignore[type-arg]
        return {
            k: stable(v) if isinstance(v, dict) else v
            for k, v in report.items()
            if "per_s" not in k and "ratio" not in k and "speedup" not in k
        }

    whole = stable(evaluate(head, checks, box, n=30_000, seed=4, repeat=1))
    monkeypatch.setattr(evaluation, "BLOCK", 3001)
    blocks = stable(evaluate(head, checks, box, n=30_000, seed=4, repeat=1))
    assert whole["paper"]["false_accepts"] > 0 and "worst_false_accept" in whole["paper"]
    assert blocks == whole


def test_rays_are_judged_alike_in_chunks(monkeypatch: pytest.MonkeyPatch) -> None:
    """The fit's radial sweep judges its rays a chunk at a time (bounded memory); the feasible
    intervals are the same, bit for bit, whatever the chunk."""
    from powerhead.limits.certificate import fit as fit_module

    head = Head()
    exact = ExactCheck(head, PAPER_BOX)
    rng = np.random.default_rng(3)
    s = rng.uniform(0.62, 0.78, 700)
    gamma = rng.uniform(0.0, np.pi / 3.0, 700)
    settings = replace(settings_for(PAPER_BOX), n_r=32, bisect=8)
    r_max = fit_module.r_limit(head)
    whole = fit_module.ray_intervals(exact, s, gamma, r_max, settings)
    monkeypatch.setattr(fit_module, "RAY_CHUNK", 97)
    chunked = fit_module.ray_intervals(exact, s, gamma, r_max, settings)
    for a, b in zip(whole, chunked, strict=True):
        np.testing.assert_array_equal(a, b)
    assert np.isfinite(whole[1]).sum() > 100  # the sweep found feasible rays to compare


def test_a_fit_the_simplex_cannot_solve_is_solved_by_the_interior_point() -> None:
    """A valid head (the paper's with a = 0.215 m, over z 0.6-0.8 m, θ ≤ 40°) whose tables' linear
    program HiGHS's simplex gives up on with numerical difficulties: the fit takes the interior
    point solution instead of ending as "no check" (a failure that would be cached for good),
    and the tables it gives reject what the sampled boundary rejects."""
    from powerhead.limits.certificate.fit import fit_check, sample_boundary, settings_for

    head = replace(Head(), name="a0.215", a=0.215)
    box = OperatingBox(0.60, 0.80, np.radians(40.0))
    fit = settings_for(box)
    bd = sample_boundary(head, ExactCheck(head, box), fit)
    check = fit_check(head, bd, np.full(bd.u.size, fit.slack))
    assert check.table_size > 0 and check.slack == pytest.approx(fit.slack)
    # Off every sampled ray's feasible interval the check rejects.
    rng = np.random.default_rng(5)
    q = rng.uniform(head.limits.q_min, head.limits.q_max, size=(20_000, 3))
    exact = ExactCheck(head, box).inside(q)
    accepted = check.inside(q)
    assert accepted.any() and (accepted & ~exact).sum() <= 0.01 * accepted.sum()


def test_a_fit_no_solver_can_solve_is_a_defect_never_cached(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """When both HiGHS methods fail on the tables' programme (injected here: no head is known
    to do it), the derivation reports powerhead's defect (exit 70), not "no check for this
    head", and caches nothing: the next call tries again."""
    from types import SimpleNamespace

    from powerhead.exceptions import FitFailed, InternalError
    from powerhead.limits.certificate import fit as fit_module
    from powerhead.limits.stores.check_store import certified_check_for

    calls: list[str] = []

    def failing(*args: object, method: str = "highs", **kwargs: object) -> SimpleNamespace:
        calls.append(method)
        return SimpleNamespace(success=False, status=4, message="injected numerical failure")

    monkeypatch.setattr(fit_module, "linprog", failing)
    monkeypatch.setenv("POWERHEAD_CACHE", str(tmp_path))
    head = replace(Head(), name="lp-fails", a=0.23)
    box = OperatingBox(0.70, 0.71, np.radians(10.0))
    for _ in range(2):
        with pytest.raises(FitFailed, match="not a property of the head") as info:
            certified_check_for(head, box, max_seconds=120.0)
        assert isinstance(info.value, InternalError) and "cached" not in str(info.value)
    assert calls == ["highs", "highs-ipm"] * 2
    assert not list(tmp_path.glob("certified_*.json"))


def _table(n_s: int, n_c: int, outer: np.ndarray, inner: np.ndarray) -> np.ndarray:
    """A certified check's table vector with the given node tables ((n_s + 1) × (n_c + 1))."""
    from powerhead.limits.checks import certified_kernel as ck

    head = np.zeros(ck.CT_HEAD)
    head[ck.CT_QMIN], head[ck.CT_QMAX], head[ck.CT_SLO] = 0.4, 0.9, 0.6
    head[ck.CT_INVDS], head[ck.CT_NS], head[ck.CT_NC] = 1000.0, n_s, n_c
    head[ck.CT_INVDC], head[ck.CT_INNER] = n_c / 2.0, outer.size
    return np.concatenate([head, outer.ravel(), inner.ravel()])


def _bilinear(ct: np.ndarray, u: np.ndarray, v: np.ndarray, inner: bool) -> np.ndarray:
    """The check's interpolant at table coordinates (u, v), in numpy."""
    from powerhead.limits.checks import certified_kernel as ck

    n_s, n_c = int(ct[ck.CT_NS]), int(ct[ck.CT_NC])
    first = ck.CT_HEAD + (int(ct[ck.CT_INNER]) if inner else 0)
    nodes = ct[first : first + (n_s + 1) * (n_c + 1)].reshape(n_s + 1, n_c + 1)
    j, k = np.minimum(u.astype(int), n_s - 1), np.minimum(v.astype(int), n_c - 1)
    t, w = u - j, v - k
    a0 = nodes[j, k] + w * (nodes[j, k + 1] - nodes[j, k])
    a1 = nodes[j + 1, k] + w * (nodes[j + 1, k + 1] - nodes[j + 1, k])
    return a0 + t * (a1 - a0)


def test_a_rectangle_the_proof_calls_rejected_is_rejected_throughout() -> None:
    """The proof's test of a rectangle of table coordinates and radii (few table cells: each
    one's corners; many: the node columns interpolated in s) against the check itself on
    20 000 points of it, for 3000 random tables and rectangles, narrow and wide: wherever
    the test says "rejected", the check rejects every point."""
    from powerhead.limits.certificate.cell_kernel import rect_rejected

    rng = np.random.default_rng(11)
    n_s, n_c = 6, 8
    said = 0
    for _ in range(3000):
        outer = rng.uniform(0.0, 0.02, (n_s + 1, n_c + 1))
        inner = np.where(rng.random((n_s + 1, n_c + 1)) < 0.3, -1.0,
                         rng.uniform(-0.01, 0.015, (n_s + 1, n_c + 1)))  # fmt: skip
        ct = _table(n_s, n_c, outer, inner)
        u_lo, v_lo = rng.uniform(0, n_s), rng.uniform(0, n_c)
        u_hi = min(n_s, u_lo + rng.choice([0.05, 0.5, 3.0]))
        v_hi = min(n_c, v_lo + rng.choice([0.05, 0.5, 8.0]))
        r_lo = rng.uniform(0.0, 0.02)
        r_hi = r_lo + rng.choice([1e-6, 1e-3, 5e-3])
        if not rect_rejected(ct, u_lo, u_hi, v_lo, v_hi, r_lo, r_hi):
            continue
        said += 1
        u = rng.uniform(u_lo, u_hi, 20_000)
        v = rng.uniform(v_lo, v_hi, 20_000)
        r = rng.uniform(r_lo, r_hi, 20_000)
        accepted = (_bilinear(ct, u, v, True) <= r) & (r <= _bilinear(ct, u, v, False))
        assert not accepted.any()
    assert said > 300  # the test is exercised, wide rectangles included


def test_a_near_vertical_cell_is_rejected_where_the_inner_table_rises_steeply() -> None:
    """Where a limit binds at the vertical pose (r = 0, c any: every column of the table), the
    inner table rises steeply in s from "no hole" (−1 m) to a hole of 12 mm. A cell at
    u = 1.85..1.95 with r below 1 um lies where the check's R_in is 8-12 mm: the proof now
    calls it rejected; the nodes alone (−1 m among them) left it open, and such cells kept
    three heads' proofs from ending."""
    from powerhead.limits.certificate.cell_kernel import rect_rejected

    n_s, n_c = 4, 32
    outer = np.full((n_s + 1, n_c + 1), 0.13)
    inner = np.full((n_s + 1, n_c + 1), -1.0)
    inner[2], inner[3:] = 0.012, 0.02
    inner[1] = -0.0079
    ct = _table(n_s, n_c, outer, inner)
    assert rect_rejected(ct, 1.85, 1.95, 0.0, float(n_c), 0.0, 1e-6)
    assert _bilinear(ct, np.array([1.85]), np.array([3.0]), True)[0] > 0.0085
    # Below where R_in crosses 0 (u < 1.4), the check accepts small r: not rejected.
    assert not rect_rejected(ct, 1.0, 1.3, 0.0, float(n_c), 0.0, 1e-6)
