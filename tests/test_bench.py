"""The benchmark runs (at tiny sizes, so that it cannot rot); no timing is asserted."""

from __future__ import annotations

import json

import pytest

from powerhead.app.bench import TARGETS
from powerhead.app.cli import main


def test_bench_smoke(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["bench", "--tiny", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    for key, *_ in TARGETS:
        assert key in data and data[key] is not None and data[key] > 0, key
    assert data["fk_max_residual_m"] <= 1e-12
    assert data["machine"]["cores"] >= 1 and data["scaling"]
    assert set(data["verdicts"].values()) <= {"met", "MISSED", "reference", "not measured"}
