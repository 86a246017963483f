"""Design sweeps on a real Dask LocalCluster: results against direct calls, a worker killed
mid-sweep, a client killed and resumed, and the spec's validation."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from powerhead.app.cli import main
from powerhead.app.design.metrics import design_id, evaluate_design
from powerhead.app.design.spec import load_spec
from powerhead.app.design.sweep import RESULTS, Engine, Store, candidate_designs, run_sweep
from powerhead.robot.head import Head
from powerhead.workspace.boundary_search import compute_workspace

SPEC = """
[parameters]
a = [0.23, 0.28]
e = [0.42, 0.52]
"limits.q_max" = [0.88, 0.95]

[sampling]
method = "lhs"
n = {n}
seed = 3

[objectives]
maximize = ["dexterous_volume_l", "dexterous_theta_max_deg"]
minimize = ["paper_false_accept_rate"]

[metrics]
samples = 2000
"""


def _spec(tmp: Path, n: int) -> Path:
    path = tmp / "spec.toml"
    path.write_text(SPEC.format(n=n))
    return path


def _rows(path: Path) -> list[dict[str, str]]:
    return list(csv.DictReader(path.open()))


@pytest.fixture(scope="module")
def cluster():  # type: ignore[no-untyped-def]
    from distributed import LocalCluster

    c = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                     dashboard_address=None, silence_logs=50)  # fmt: skip
    yield c
    c.close()


def test_sweep_matches_direct_calls_and_the_report(cluster, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    spec = load_spec(_spec(tmp_path, 19))
    engine = Engine.start(cluster.scheduler_address, None)
    try:
        rows = run_sweep(spec, tmp_path / "out", engine)
    finally:
        engine.close()
    stored = _rows(tmp_path / "out" / RESULTS)
    assert len(stored) == 20 and len({r["id"] for r in stored}) == 20
    assert {r["status"] for r in stored} <= {"ok", "failed"}
    # Two designs against a direct, single-process evaluation of the same parameters.
    settings = spec.to_dict()
    for row in rows[1:3]:
        direct = evaluate_design(settings, {k: float(row[k]) for k in spec.parameters})
        for key in ("reachable_volume_l", "dexterous_volume_l", "paper_false_accept_rate"):
            assert float(row[key]) == pytest.approx(direct[key], rel=1e-12, abs=1e-12), key
    # The base head (the paper's) reproduces its own workspace report's numbers.
    base = rows[0]
    assert design_id({k: float(base[k]) for k in spec.parameters}) == base["id"]
    assert (
        main(["workspace", "--resolution", "coarse", "--out", str(tmp_path / "ws"), "--quiet"]) == 0
    )
    ws_summary = json.loads((tmp_path / "ws" / "summary.json").read_text())
    assert float(base["reachable_volume_l"]) == pytest.approx(
        1e3 * ws_summary["volume_tool_m3"], rel=1e-12
    )
    assert float(base["reachable_volume_l"]) == pytest.approx(
        1e3 * compute_workspace(Head(), "coarse").volume_tool, rel=1e-12
    )


def test_nsga2_evaluates_each_population_in_parallel(cluster, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    text = SPEC.format(n=4).replace(
        'method = "lhs"', 'method = "nsga2"\npopulation = 4\ngenerations = 2'
    )
    spec_path = tmp_path / "nsga.toml"
    spec_path.write_text(text)
    spec = load_spec(spec_path)
    engine = Engine.start(cluster.scheduler_address, None)
    try:
        rows = run_sweep(spec, tmp_path / "out", engine)
    finally:
        engine.close()
    assert len(rows) == 1 + 4 * 2  # the base head, then two generations of four
    stored = _rows(tmp_path / "out" / RESULTS)
    assert len({r["id"] for r in stored}) == len(stored) >= 5
    for row in stored:
        for key in spec.parameters:
            lo, hi = spec.parameters[key]
            assert lo - 1e-12 <= float(row[key]) <= hi + 1e-12 or row["id"] == rows[0]["id"]


def test_a_design_that_cannot_be_evaluated_is_a_row() -> None:
    from powerhead.robot import head_file

    settings = {"base_toml": head_file.dumps(Head()), "z_range": [0.62, 0.75],
                "resolution": "coarse", "samples": 2000, "certified": False}  # fmt: skip
    empty = evaluate_design(settings, {"limits.q_max": 0.41, "a": 0.05})
    assert empty["status"] == "failed" and "no pose" in empty["reason"]
    invalid = evaluate_design(settings, {"limits.q_min": 0.95})
    assert invalid["status"] == "failed" and "q_min" in invalid["reason"]


def test_a_killed_worker_loses_no_design(cluster, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    spec = load_spec(_spec(tmp_path, 12))
    engine = Engine.start(cluster.scheduler_address, None)
    store = Store.open(tmp_path / "results.csv", spec, resume=False)
    pids = list(engine.client.run(os.getpid).values())
    killed: list[int] = []

    def progress(_: int) -> None:
        if len(store.rows) == 3 and not killed:
            os.kill(pids[0], signal.SIGKILL)  # a worker dies with designs in flight
            killed.append(pids[0])

    try:
        designs = candidate_designs(spec)
        engine.evaluate(spec.to_dict(), designs, store, progress)
        engine.client.wait_for_workers(2, timeout=60)  # the nanny has restarted it
        new_pids = list(engine.client.run(os.getpid).values())
    finally:
        engine.close()
    assert killed and killed[0] not in new_pids
    stored = _rows(tmp_path / "results.csv")
    assert sorted(r["id"] for r in stored) == sorted({design_id(d) for d in designs})


def test_resume_after_the_client_is_killed(tmp_path: Path) -> None:
    spec_path = _spec(tmp_path, 10)
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "powerhead.app.cli_entry", "design", str(spec_path), "--out", str(out),
           "--workers", "2", "--quiet"]  # fmt: skip
    proc = subprocess.Popen(
        cmd, start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
    )
    try:
        deadline = time.monotonic() + 180
        while time.monotonic() < deadline:
            if (out / RESULTS).exists() and len(_rows(out / RESULTS)) >= 3:
                break
            time.sleep(0.2)
        else:
            pytest.fail("the sweep stored no designs in 180 s")
    finally:
        os.killpg(proc.pid, signal.SIGKILL)  # the client and its local workers, at once
        proc.wait()
    before = {r["id"]: r for r in _rows(out / RESULTS)}
    assert 3 <= len(before) < 11
    assert (
        main(["design", str(spec_path), "--out", str(out), "--workers", "2", "--resume", "--quiet"])
        == 0
    )
    after = _rows(out / RESULTS)
    ids = [r["id"] for r in after]
    assert len(ids) == len(set(ids)) == 11
    for r in after:  # the designs finished before the kill were kept, not computed again
        if r["id"] in before:
            assert r == before[r["id"]]
    assert (out / "pareto.csv").is_file() and (out / "summary.md").is_file()
    assert any((out / "best").glob("design_*.toml"))
    assert main(["design", str(spec_path), "--out", str(out), "--workers", "1", "--quiet"]) == 2


@pytest.mark.parametrize(
    ("edit", "needle"),
    [
        (lambda s: s.replace("a = [0.23, 0.28]", "a = [0.28, 0.23]"), "parameters.a"),
        (lambda s: s.replace("a = [0.23", "spin = [0.23"), "parameters.spin"),
        (lambda s: s.replace('"paper_false_accept_rate"', '"speed"'), "objectives.minimize"),
        (lambda s: s.replace('method = "lhs"', 'method = "swarm"'), "sampling.method"),
        (lambda s: s.replace("samples = 2000", "samples = 2000\nfoo = 1"), "metrics.foo"),
        (
            lambda s: s + "\n[constraints]\ncertified_false_reject_rate = { max = 0.01 }\n",
            "metrics.certified",
        ),
        (lambda s: s.replace("n = {n}", "n = -3"), "sampling.n"),
        (lambda s: "not toml [", "not valid TOML"),
    ],
)
def test_bad_specs_are_one_line_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], edit, needle: str
) -> None:  # type: ignore[no-untyped-def]
    path = tmp_path / "bad.toml"
    path.write_text(edit(SPEC).replace("{n}", "5"))
    assert main(["design", str(path), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0], err
    assert not (tmp_path / "o").exists()
