"""The store of certified checks: the user cache directory, entries keyed by head, box and
code version, verified before use (key, hash, proven flag), failures cached with their reason,
and the provenance the report prints."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import pytest

from powerhead.app import check_store
from powerhead.app.check_store import (
    cache_dir,
    cache_key,
    certified_check_for,
    check_hash,
    provenance,
    stored_form,
)
from powerhead.exceptions import CertificationError
from powerhead.limits.checks.box import OperatingBox
from powerhead.robot.head import Head, Limits

HEAD = Head()
#: A box of the paper's head that ships no check.
BOX = OperatingBox(0.60, 0.80, math.radians(35.0))


def test_cache_directory_follows_the_environment(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    monkeypatch.delenv("POWERHEAD_CACHE", raising=False)
    monkeypatch.delenv("XDG_CACHE_HOME", raising=False)
    assert cache_dir() == Path.home() / ".cache" / "powerhead"
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert cache_dir() == tmp_path / "xdg" / "powerhead"
    monkeypatch.setenv("POWERHEAD_CACHE", str(tmp_path / "mine"))
    assert cache_dir() == tmp_path / "mine"


def test_key_changes_with_head_box_and_code(monkeypatch: pytest.MonkeyPatch) -> None:
    key = cache_key(HEAD, BOX)
    assert key != cache_key(HEAD, OperatingBox())
    assert key != cache_key(dataclasses.replace(HEAD, e=0.49), BOX)
    monkeypatch.setattr(check_store, "CHECK_VERSION", "another")
    assert key != cache_key(HEAD, BOX)


def test_shipped_check_is_verified_and_named(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(check_store, "_MEMO", {})
    check = certified_check_for(HEAD)
    origin = provenance(HEAD)
    assert origin["source"] == "shipped" and origin["hash"] == check_hash(check)
    assert check.certificate["proven"] is True


def test_cache_entry_is_used_only_when_it_verifies(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    monkeypatch.setenv("POWERHEAD_CACHE", str(tmp_path))
    monkeypatch.setattr(check_store, "_MEMO", {})
    proven = certified_check_for(HEAD)  # any proven check serves to exercise the store
    key = cache_key(HEAD, BOX)
    entry = stored_form(proven, key)
    path = tmp_path / f"certified_{key}.json"
    path.write_text(json.dumps(entry))
    assert certified_check_for(HEAD, BOX) == proven
    assert provenance(HEAD, BOX)["source"] == "cache"
    # Tampered table, a wrong key, or a check that is not proven: never used.
    tampered = json.loads(json.dumps(entry))
    tampered["check"]["outer"][3][0] += 1e-3
    unproven = json.loads(json.dumps(entry))
    unproven["check"]["certificate"]["proven"] = False
    unproven["hash"] = check_hash(check_store.CertifiedCheck.from_dict(unproven["check"]))
    wrong_key = dict(entry, key="0" * 20)
    for bad in (tampered, unproven, wrong_key, {"version": "1"}, "not an entry"):
        assert check_store._verified(bad, key) is None
    assert check_store._verified(entry, key) == proven


def test_failure_is_cached_with_its_reason(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.setenv("POWERHEAD_CACHE", str(tmp_path))
    monkeypatch.setattr(check_store, "_MEMO", {})
    # No pose keeps every leg 0.5 m from the spindle: the workspace is empty.
    empty = dataclasses.replace(HEAD, name="empty", limits=Limits(delta_min=0.5))
    with pytest.raises(CertificationError, match="the workspace is empty") as first:
        certified_check_for(empty)
    stored = json.loads(next(tmp_path.glob("certified_*.json")).read_text())
    assert stored["failure"] == str(first.value) and stored["key"] == cache_key(
        empty, OperatingBox()
    )
    with pytest.raises(CertificationError, match="cached in"):
        certified_check_for(empty)
