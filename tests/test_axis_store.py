"""The exported machine's axis limits in the user cache: used when they verify, else derived."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from powerhead.limits.paths.axis_limits import machine_axis_limits
from powerhead.limits.stores import axis_store
from powerhead.robot.head import Head
from powerhead.robot.machine import Machine


def test_cached_limits_are_used_only_when_they_verify(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("POWERHEAD_CACHE", str(tmp_path))
    head, machine = Head(), Machine()
    want = machine_axis_limits(head, machine)
    first = axis_store.axis_limits_for(head, machine)
    np.testing.assert_array_equal(first.velocity, want.velocity)
    (entry,) = tmp_path.glob("axis_limits_*.json")
    # An edited entry (a speed made larger) with its key intact is refused for a non-finite
    # or negative number, and an entry of another key is never used.
    stored = json.loads(entry.read_text())
    for bad in ({"velocity": [float("nan")] * 5}, {"acceleration": [-1.0] * 5}, {"key": "x"}):
        entry.write_text(json.dumps({**stored, **bad}))
        got = axis_store.axis_limits_for(head, machine)
        np.testing.assert_array_equal(got.acceleration, want.acceleration)
    entry.write_text("{truncated")
    np.testing.assert_array_equal(axis_store.axis_limits_for(head, machine).lower, want.lower)
    # Another head has another entry.
    axis_store.axis_limits_for(Head(a=0.26, name="other"), machine)
    assert len(list(tmp_path.glob("axis_limits_*.json"))) == 2
