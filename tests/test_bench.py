"""The benchmark runs (at tiny sizes, so that it cannot rot); no timing is asserted."""

from __future__ import annotations

import json

import pytest

from powerhead.app.bench.bench import TARGETS
from powerhead.app.cli import main

#: Figures that the tiny run does not measure (the proof: minutes; 400 calibration
#: measurements: seconds).
FULL_RUN_ONLY = {"proof_s", "proof_peak_mb", "calibration_400_s"}


def test_bench_smoke(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["bench", "--tiny", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    for key, *_ in TARGETS:
        if key in FULL_RUN_ONLY:
            assert data["verdicts"][key] == "not measured", key
            continue
        assert key in data and data[key] is not None and data[key] > 0, key
    assert data["fk_max_residual_m"] <= 1e-12
    assert data["machine"]["cores"] >= 1 and data["scaling"]
    assert set(data["verdicts"].values()) <= {"met", "MISSED", "reference", "not measured"}


def test_memory_bench_measures_a_session(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """The memory harness runs a command with its interpreter child (nc runs rs274) and reports
    a plausible peak; the full sizes run in `powerhead bench --memory`."""
    from powerhead.app.bench.memory_bench import CASES, LIMIT_MB, measure

    case = next(c for c in CASES if c.name == "nc (samples)")
    got = measure(case, tmp_path, 0.002)
    assert got.expected and got.status == 0
    assert 60.0 < got.peak_mb < LIMIT_MB  # Python with numpy is over 60 MB resident
    assert (tmp_path / "ns" / "summary.json").is_file()
