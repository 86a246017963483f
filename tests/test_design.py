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
    spec = load_spec(_spec(tmp_path, 9))
    engine = Engine.start(cluster.scheduler_address, None)
    try:
        rows = run_sweep(spec, tmp_path / "out", engine)
    finally:
        engine.close()
    stored = _rows(tmp_path / "out" / RESULTS)
    assert len(stored) == 10 and len({r["id"] for r in stored}) == 10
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
    spec = load_spec(_spec(tmp_path, 7))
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


def _session(sid: int) -> list[str]:
    """The live (not zombie) processes of session ``sid``, as "pid command"."""
    found = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            text = stat.read_text()
        except OSError:
            continue
        fields = text[text.rindex(")") + 2 :].split()
        if int(fields[3]) == sid and fields[0] != "Z":
            found.append(f"{stat.parent.name} {text[text.index('(') : text.rindex(')') + 1]}")
    return found


def _start_design(cmd: list[str], tmp: Path) -> subprocess.Popen[bytes]:
    return subprocess.Popen(
        cmd, start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        env={**os.environ, "TMPDIR": str(tmp)},
    )  # fmt: skip


def _wait_until(what: str, done, seconds: float = 180.0) -> None:  # type: ignore[no-untyped-def]
    deadline = time.monotonic() + seconds
    while not done():
        if time.monotonic() > deadline:
            pytest.fail(f"{what} within {seconds:.0f} s")
        time.sleep(0.1)


def _left_behind(proc: subprocess.Popen[bytes], tmp: Path) -> None:
    """After the client ``proc`` ended: no process of its session, nothing in its TMPDIR."""
    _wait_until("no worker, watcher or tracker left", lambda: not _session(proc.pid), 30.0)
    _wait_until("the scratch folder removed", lambda: not any(tmp.iterdir()), 30.0)


def test_killing_the_client_leaves_nothing_and_it_resumes(tmp_path: Path) -> None:
    """SIGKILL, then SIGTERM, of the design process alone (not its group): its workers, the
    scratch watcher and multiprocessing's tracker go, the scratch folder goes, and a resumed
    sweep keeps the designs stored before the kill."""
    spec_path = _spec(tmp_path, 6)
    out, tmp = tmp_path / "out", tmp_path / "tmp"
    tmp.mkdir()
    cmd = [sys.executable, "-m", "powerhead.app.cli", "design", str(spec_path), "--out", str(out),
           "--workers", "2", "--quiet"]  # fmt: skip
    proc = _start_design(cmd, tmp)
    try:
        _wait_until(
            "three designs stored",
            lambda: (out / RESULTS).exists() and len(_rows(out / RESULTS)) >= 3,
        )
        assert len(_session(proc.pid)) >= 4, _session(proc.pid)  # client, watcher, 2 workers
    finally:
        proc.kill()
        proc.wait()
    _left_behind(proc, tmp)
    before = {r["id"]: r for r in _rows(out / RESULTS)}
    assert 3 <= len(before) < 7
    # SIGTERM while the resumed sweep's cluster runs: exit 143 after stopping everything.
    proc = _start_design([*cmd, "--resume"], tmp)
    try:
        _wait_until("the workers started", lambda: len(_session(proc.pid)) >= 4)
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(timeout=60) == 143
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    _left_behind(proc, tmp)
    assert (
        main(["design", str(spec_path), "--out", str(out), "--workers", "2", "--resume", "--quiet"])
        == 0
    )
    after = _rows(out / RESULTS)
    ids = [r["id"] for r in after]
    assert len(ids) == len(set(ids)) == 7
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
