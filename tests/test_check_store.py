"""The store of certified checks: the user cache directory, entries keyed by head, box and
code version, verified before use (key, hash, proven flag), failures cached with their reason,
and the provenance the report prints."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import pytest

from powerhead.exceptions import CertificationError, InputError
from powerhead.limits.checks.box import PAPER_BOX, OperatingBox
from powerhead.limits.stores import check_store
from powerhead.limits.stores.check_store import (
    cache_dir,
    cache_key,
    certified_check_for,
    check_hash,
    provenance,
    stored_form,
)
from powerhead.robot.bodies import CollisionSizes
from powerhead.robot.head import Head, Limits

HEAD = Head()
#: A box of the paper's head that ships no check. It holds the paper's box, so the paper box's
#: shipped check, which accepts nothing outside that, is a sound stand-in for BOX's entry.
BOX = OperatingBox(0.60, 0.80, math.radians(40.0))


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
    # Names and bodies are not the check's business; a head whose short legs need shorter
    # bodies than the default ones has a key too.
    bodies = CollisionSizes(leg_cylinder_length=0.25, leg_rod_length=0.25)
    assert key == cache_key(dataclasses.replace(HEAD, name="x", collision=bodies), BOX)
    short = Head(limits=Limits(q_min=0.30), collision=bodies)
    assert cache_key(short, BOX) != key
    monkeypatch.setattr(check_store, "CHECK_VERSION", "another")
    assert key != cache_key(HEAD, BOX)


def test_shipped_check_is_verified_and_named(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(check_store, "_MEMO", {})
    check = certified_check_for(HEAD)
    origin = provenance(HEAD)
    assert origin["source"] == "shipped" and origin["hash"] == check_hash(check)
    assert check.certificate["proven"] is True


def _rebound(entry: dict) -> dict:  # type: ignore[type-arg]
    """An edited entry with every hash recomputed, as a careful forger would."""
    entry["hash"] = check_hash(check_store.CertifiedCheck.from_dict(entry["check"]))
    entry["binding"] = check_store.binding_hash(entry)
    return entry


def test_cache_entry_is_used_only_when_it_verifies(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    monkeypatch.setenv("POWERHEAD_CACHE", str(tmp_path))
    monkeypatch.setattr(check_store, "_MEMO", {})
    proven = certified_check_for(HEAD, PAPER_BOX)  # sound for BOX too (see BOX)
    key = cache_key(HEAD, BOX)
    entry = stored_form(proven, HEAD, BOX, key)
    path = tmp_path / f"certified_{key}.json"
    path.write_text(json.dumps(entry))
    assert certified_check_for(HEAD, BOX) == proven
    assert provenance(HEAD, BOX)["source"] == "cache"
    assert check_store._verified(entry, HEAD, BOX, key) == proven

    def edited(change) -> dict:  # type: ignore[no-untyped-def, type-arg]
        e = json.loads(json.dumps(entry))
        change(e)
        return e

    # Every outer node moved out by 10 mm, hashes recomputed: the spot check finds it.
    def widen(e: dict) -> None:  # type: ignore[type-arg]
        e["check"]["outer"] = [[x + 0.01 for x in row] for row in e["check"]["outer"]]
        _rebound(e)

    with pytest.raises(CertificationError, match="seeded poses that the exact check rejects"):
        check_store.entry_of(edited(widen), HEAD, BOX, key)
    other = dataclasses.replace(HEAD, name="other", e=0.52)
    other_key = cache_key(other, BOX)
    # The paper head's entry with another head's key written in (hashes recomputed), or
    # offered for another head: refused.
    forged = edited(lambda e: _rebound(e.update(key=other_key) or e))
    with pytest.raises(CertificationError, match="made for another head"):
        check_store.entry_of(forged, other, BOX, other_key)
    with pytest.raises(CertificationError, match="binding hash"):
        check_store.entry_of(edited(lambda e: e.update(key=other_key)), other, BOX, other_key)
    with pytest.raises(CertificationError, match="another box"):
        check_store.entry_of(entry, HEAD, OperatingBox(), key)
    # A table edited without its hashes, an unproven check, a wrong key, junk: never used.
    tampered = edited(lambda e: e["check"]["outer"][3].__setitem__(0, 1.0))
    unproven = edited(lambda e: _rebound(e["check"]["certificate"].update(proven=False) or e))
    for bad in (tampered, unproven, dict(entry, key="0" * 20), {"version": "1"}, "not an entry"):
        assert check_store._verified(bad, HEAD, BOX, key) is None
    # A truncated cache file is re-derived, not used: here the derivation is the fit's failure
    # for an empty workspace, which shows the entry was not taken.
    path.write_text(json.dumps(entry)[:5000])
    monkeypatch.setattr(check_store, "_MEMO", {})
    calls = []

    def derive(*args, **kwargs):  # type: ignore[no-untyped-def]
        calls.append(args)
        return proven

    monkeypatch.setattr("powerhead.limits.certificate.proof.derive_certified_check", derive)
    assert certified_check_for(HEAD, BOX) == proven and len(calls) == 1
    assert check_store._verified(json.loads(path.read_text()), HEAD, BOX, key) == proven


def test_a_proof_stopped_by_its_limit_is_not_cached(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    """A try that runs out of time says so, and the next call tries again."""
    from powerhead.exceptions import ProofStopped
    from powerhead.limits.certificate import proof
    from powerhead.limits.certificate.fit import settings_for

    monkeypatch.setenv("POWERHEAD_CACHE", str(tmp_path))
    monkeypatch.setattr(check_store, "_MEMO", {})
    # A coarse grid: the boundary sampling before the try takes well under a second.
    quick = dataclasses.replace(
        settings_for(BOX), ds=0.004, n_c=4, sub=2, max_seconds=0.0, max_tries=1, last_resort=False
    )
    real = proof.derive_certified_check

    def derive(head, box, fit=None, progress=None):  # type: ignore[no-untyped-def]
        return real(head, box, quick, progress)

    monkeypatch.setattr("powerhead.limits.certificate.proof.derive_certified_check", derive)
    for _ in range(2):  # not "cached in": tried again each time
        with pytest.raises(ProofStopped, match="time limit \\(0 s a try") as again:
            certified_check_for(HEAD, BOX)
        assert "cached in" not in str(again.value)
    assert not list(tmp_path.glob("certified_*.json"))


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


def test_verify_reproves_a_stored_check_and_refuses_an_edited_one(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """`powerhead verify` on what `export-check --lang json` writes: the proof runs again (here
    stopped by a 1 s limit: the full proof is tests/regenerate_shipped.py's), an edited file is
    refused, and a file that is no stored check is bad input."""
    from powerhead.app.cli import main

    entry = tmp_path / "box.json"
    box = ["--z-platform-range", "0.624", "0.754", "--theta-max-deg", "39"]
    assert main(["export-check", "--lang", "json", "--method", "certified", *box,
                 "--out", str(entry)]) == 0  # fmt: skip
    stored = json.loads(entry.read_text())
    assert check_store.entry_of(stored, HEAD, PAPER_BOX, None).certificate["proven"] is True
    capsys.readouterr()
    assert main(["verify", str(entry), "--max-seconds", "1", "--json"]) == 1
    out = json.loads(capsys.readouterr().out)
    assert out["verdict"] == "not proven" and out["stopped_by"] == "time"
    assert 0.0 < out["unsettled_volume_fraction"] < 1.0 and out["cells_checked"] > 0
    stored["check"]["outer"] = [[x + 0.01 for x in row] for row in stored["check"]["outer"]]
    entry.write_text(json.dumps(_rebound(stored)))
    assert main(["verify", str(entry)]) == 1
    assert "REFUSED" in capsys.readouterr().out
    entry.write_text(json.dumps(stored)[:-40])
    assert main(["verify", str(entry)]) == 2
    assert "is not a JSON stored check" in capsys.readouterr().err
    assert main(["export-check", "--lang", "json", "--method", "paper",
                 "--out", str(tmp_path / "p.json")]) == 2  # fmt: skip


def test_the_derivation_keeps_its_time_budget(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    """One budget covers the whole derivation, last resort included: a head that has no check
    yet, given 1.5 s, stops within a few seconds of them with ProofStopped naming the budget and
    --max-seconds (exit 4 from the CLI), and nothing is cached, so a later call with more time
    derives it."""
    import time

    from powerhead.app.cli import main
    from powerhead.exceptions import ProofStopped
    from powerhead.robot.head_file import save_head

    monkeypatch.setenv("POWERHEAD_CACHE", str(tmp_path))
    monkeypatch.setattr(check_store, "_MEMO", {})
    other = dataclasses.replace(HEAD, name="budget", a=0.215)
    start = time.perf_counter()
    with pytest.raises(ProofStopped, match=r"budget of 1\.5 s") as stopped:
        certified_check_for(other, BOX, max_seconds=1.5)
    assert time.perf_counter() - start < 1.5 + 10.0  # the budget, and one chunk of rays over it
    assert "--max-seconds" in str(stopped.value)
    assert not list(tmp_path.glob("certified_*.json"))
    head_file = tmp_path / "budget.toml"
    save_head(other, head_file)
    status = main(["check", "--head", str(head_file), "--method", "certified",
                   "--z-platform-range", "0.6", "0.8", "--theta-max-deg", "40",
                   "--max-seconds", "1.5", "--q", "0.6", "0.6", "0.6"])  # fmt: skip
    assert status == 4
    with pytest.raises(InputError, match="max_seconds"):
        certified_check_for(other, BOX, max_seconds=float("nan"))


def test_the_derivation_keeps_its_memory_limit(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A derivation past its resident-memory limit stops with MemoryStopped naming the limit and
    --max-memory (exit 4 from the CLI), and nothing is cached."""
    from powerhead.app.cli import main
    from powerhead.exceptions import MemoryStopped
    from powerhead.robot.head_file import save_head

    monkeypatch.setenv("POWERHEAD_CACHE", str(tmp_path))
    monkeypatch.setattr(check_store, "_MEMO", {})
    other = dataclasses.replace(HEAD, name="memory", a=0.215)
    with pytest.raises(MemoryStopped, match="memory limit of 64 MB") as stopped:
        certified_check_for(other, BOX, max_memory_mb=64.0)
    assert "--max-memory" in str(stopped.value) and "cached in" not in str(stopped.value)
    head_file = tmp_path / "memory.toml"
    save_head(other, head_file)
    status = main(["check", "--head", str(head_file), "--method", "certified",
                   "--z-platform-range", "0.6", "0.8", "--theta-max-deg", "40",
                   "--max-memory", "64", "--q", "0.6", "0.6", "0.6"])  # fmt: skip
    assert status == 4 and "--max-memory" in capsys.readouterr().err
    assert not list(tmp_path.glob("certified_*.json"))
    with pytest.raises(InputError, match="max_memory_mb"):
        certified_check_for(other, BOX, max_memory_mb=-1.0)
    assert main(["check", "--max-memory", "10", "--q", "0.6", "0.6", "0.6"]) == 2
