"""The certified check of a head as built: cubes of readings proven inside by a Krawczyk
enclosure of its Newton pose and bounds of every margin over it, held to its exact check.

Small sizes here (3 halvings and one more inside: 4 mm cubes, seconds); the full size (0.5 mm
cubes, 10⁶ poses) is
``benchmarks/bench_as_built_certified.py``.
"""

from __future__ import annotations

import numpy as np
import pytest

from powerhead.app.cli import main
from powerhead.calibration.simulation import BuildErrors, built_with_errors
from powerhead.exceptions import MemoryStopped
from powerhead.limits.certificate.as_built_cell_kernel import (
    INSIDE,
    N_DIAG,
    OUTSIDE,
    ab_cells,
)
from powerhead.limits.certificate.as_built_proof import (
    prove_as_built,
    reading_box,
    scale_length,
)
from powerhead.limits.checks.as_built_certified_check import AsBuiltCertificate
from powerhead.limits.checks.as_built_check import AsBuiltExactCheck
from powerhead.limits.checks.as_built_kernel import as_built_params
from powerhead.limits.checks.box import OperatingBox
from powerhead.limits.checks.exact_check import WORKING_MODE_THETA_MAX
from powerhead.limits.stores import as_built_check_store as store
from powerhead.robot import head_file
from powerhead.robot.head import Head

HEAD = Head()
ASB = built_with_errors(HEAD, BuildErrors(), np.random.default_rng(11))[0]
LEVELS = 3


@pytest.fixture(scope="module")
def cert():  # type: ignore[no-untyped-def]
    return prove_as_built(ASB, levels=LEVELS)


def _in_cubes(cert, level: int, count: int, rng) -> np.ndarray:  # type: ignore[no-untyped-def]
    """``count`` readings drawn uniformly in the cubes proven inside at ``level``."""
    keys = cert.inside[level]
    n = cert.n0 << level
    pick = keys[rng.integers(0, keys.size, count)]
    ijk = np.stack([pick % n, (pick // n) % n, pick // (n * n)], axis=1)
    return cert.lo[None, :] + (ijk + rng.random((count, 3))) * (cert.size / n)


def _busiest(cert) -> int:  # type: ignore[no-untyped-def]
    """The level with the most cubes proven inside."""
    return int(np.argmax([k.size for k in cert.inside]))


def test_every_accepted_reading_is_inside_by_the_exact_check(cert) -> None:  # type: ignore[no-untyped-def]
    rng = np.random.default_rng(5)
    exact = AsBuiltExactCheck(ASB)
    uniform = cert.lo[None, :] + cert.size * rng.random((100_000, 3))
    accepted = cert.accepts(uniform)
    inside = exact.inside(uniform)
    assert accepted.sum() > 0.3 * inside.sum()  # a check that accepts a real part
    assert not np.any(accepted & ~inside)
    # Readings in the proven cubes of each level, and on their corners.
    for level in range(cert.levels):
        if cert.inside[level].size == 0:
            continue
        rho = _in_cubes(cert, level, 4000, rng)
        assert cert.accepts(rho).all()
        assert exact.inside(rho).all(), f"level {level}"
    # NaN, and readings outside the box, are rejected.
    assert not cert.accepts([[np.nan, 0.6, 0.6], [10.0, 0.6, 0.6], [-1.0, -1.0, -1.0]]).any()


def _cells(h_lo: float, h_hi: float, count: int, seed: int):  # type: ignore[no-untyped-def]
    rng = np.random.default_rng(seed)
    lo, size = reading_box(ASB)
    rho = np.ascontiguousarray(lo[None, :] + size * rng.random((count, 3)))
    h = np.exp(rng.uniform(np.log(h_lo), np.log(h_hi), count))
    return rho, h, rng


@pytest.mark.parametrize("h_lo, h_hi", [(1e-5, 2e-4), (2e-4, 2e-3)])
def test_the_cell_bound_holds_at_points_of_the_cell(h_lo: float, h_hi: float) -> None:
    """Each cell's lower bound of its smallest margin holds at its corners and at random
    points in it; a cell proven inside is inside there, one proven outside outside. (A bound
    made 30 % tighter than the argument gives fails this.)"""
    p = as_built_params(ASB, OperatingBox(), float(WORKING_MODE_THETA_MAX))
    c = scale_length(ASB)
    rho, hs, rng = _cells(h_lo, h_hi, 1500, 7)
    exact = AsBuiltExactCheck(ASB)
    corners = np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)], float)
    checked = {INSIDE: 0, OUTSIDE: 0, "bounded": 0}
    for k in range(rho.shape[0]):
        code = np.empty(1, np.int8)
        diag = np.empty((1, N_DIAG))
        ab_cells(p, c, rho[k : k + 1], float(hs[k]), code, diag)
        pts = rho[k] + hs[k] * np.vstack([corners, 2 * rng.random((24, 3)) - 1])
        inside, margins = exact.compiled_margins(pts)
        if code[0] == INSIDE:
            assert inside.all()
            checked[INSIDE] += 1
        elif code[0] == OUTSIDE:
            assert not inside.any()
            checked[OUTSIDE] += 1
        if np.isfinite(diag[0, 0]) and 0 <= diag[0, 1] < 25:
            assert not np.isnan(margins).any()
            assert margins.min(axis=0).min() >= diag[0, 0] - 1e-9
            checked["bounded"] += 1
    assert min(checked.values()) > 50, checked


def test_the_drawing_through_the_general_path_is_certified_soundly() -> None:
    """The drawing as a head as built (its own joints): the certificate holds for it too."""
    from powerhead.robot.as_built import as_built

    asb = as_built(HEAD)
    cert = prove_as_built(asb, levels=LEVELS)
    rng = np.random.default_rng(9)
    rho = np.vstack([cert.lo[None, :] + cert.size * rng.random((50_000, 3)),
                     _in_cubes(cert, _busiest(cert), 20_000, rng)])  # fmt: skip
    accepted = cert.accepts(rho)
    assert accepted.sum() > 20_000
    assert not np.any(accepted & ~AsBuiltExactCheck(asb).inside(rho))


def test_the_cache_binds_key_and_tables(cert, tmp_path) -> None:  # type: ignore[no-untyped-def]
    box = OperatingBox()
    key = store.certificate_key(ASB, box, cert.n0, LEVELS)
    path = tmp_path / "c.npz"
    store.save_certificate(path, key, cert)
    loaded = store.load_certificate(path, key)
    assert loaded is not None and all(
        np.array_equal(a, b) for a, b in zip(loaded.inside, cert.inside, strict=True)
    )
    assert store.spot_check_holds(ASB, box, loaded)
    # Another key (another head, box or resolution) is refused.
    other = built_with_errors(HEAD, BuildErrors(), np.random.default_rng(12))[0]
    assert store.certificate_key(other, box, cert.n0, LEVELS) != key
    assert store.load_certificate(path, store.certificate_key(other, box, cert.n0, LEVELS)) is None
    # A truncated file is refused.
    data = path.read_bytes()
    (tmp_path / "t.npz").write_bytes(data[: len(data) // 2])
    assert store.load_certificate(tmp_path / "t.npz", key) is None
    # An edited table without its hash is refused; with its hash recomputed, the spot check
    # refuses it (every cube of the box accepted).
    n = cert.n0
    forged = AsBuiltCertificate(
        cert.lo, cert.size, n, (np.arange(n**3, dtype=np.int64),), (n**3,), 0.0, 0.0
    )
    store.save_certificate(tmp_path / "f.npz", key, forged)
    raw = dict(np.load(tmp_path / "f.npz"))
    raw["hash"] = np.array("0" * 64)
    np.savez(tmp_path / "g.npz", **raw)
    assert store.load_certificate(tmp_path / "g.npz", key) is None
    refused = store.load_certificate(tmp_path / "f.npz", key)
    assert refused is not None and not store.spot_check_holds(ASB, box, refused)


def test_check_takes_the_head_as_built_certified(cert, tmp_path, monkeypatch, capsys) -> None:  # type: ignore[no-untyped-def]
    """``check --method certified`` on a head as built: its cached certificate (the module's,
    stored under its key) decides; an entry for another key is not used."""
    cache = tmp_path / "cache"
    monkeypatch.setenv("POWERHEAD_CACHE", str(cache))
    path = tmp_path / "built.toml"
    path.write_text(head_file.dumps(HEAD, joints=ASB.joints), encoding="utf-8")
    key = store.certificate_key(ASB, OperatingBox(), cert.n0, LEVELS)
    store.save_certificate(cache / f"as_built_certified_{key}.npz", key, cert)
    got = store.as_built_certified_check(ASB, levels=LEVELS, progress=False).certificate
    assert all(np.array_equal(a, b) for a, b in zip(got.inside, cert.inside, strict=True))
    rng = np.random.default_rng(3)
    inside = _in_cubes(cert, _busiest(cert), 1, rng)[0]
    argv = ["check", "--head", str(path), "--method", "certified", "--as-built-levels", "3"]
    assert main([*argv, "--q", *map(repr, inside.tolist()), "--json"]) == 0
    assert '"inside": true' in capsys.readouterr().out
    outside = reading_box(ASB)[0] + 1e-4  # every leg at its shortest: the head is not there
    assert main([*argv, "--q", *map(repr, outside.tolist())]) == 1
    assert "OUTSIDE (certified check" in capsys.readouterr().out
    assert len(list((tmp_path / "cache").glob("as_built_certified_*.npz"))) == 1


def test_nc_names_the_head_as_builts_own_certified_check(
    cert, tmp_path, monkeypatch, capsys
) -> None:  # type: ignore[no-untyped-def]
    """``nc --method certified`` on a head as built asks its own certificate (here the module's,
    cached under the default resolution's key), and no sample it accepts is outside."""
    from powerhead.limits.certificate.as_built_proof import LEVELS as DEFAULT_LEVELS

    cache = tmp_path / "cache"  # the certificates' (the axis limits' stay in the user cache)
    monkeypatch.setattr(store, "certificate_path", lambda key: cache / f"{key}.npz")
    key = store.certificate_key(ASB, OperatingBox(), cert.n0, DEFAULT_LEVELS)
    store.save_certificate(store.certificate_path(key), key, cert)
    path = tmp_path / "built.toml"
    path.write_text(head_file.dumps(HEAD, joints=ASB.joints), encoding="utf-8")
    program = tmp_path / "p.ngc"
    program.write_text("G21 G90 G94\nG1 X20 Y-10 Z-5 A8 B-6 F2000\nG1 X0 Y0 Z0 A0 B0\nM2\n")
    argv = ["nc", str(program), "--head", str(path), "--method", "certified", "--json"]
    assert main(argv) in (0, 1)
    import json

    checks = json.loads(capsys.readouterr().out)["checks"]["certified"]
    assert checks["accepted"] > 0 and checks["false_accepts"] == 0


def test_a_proof_past_its_time_says_so_and_caches_nothing(tmp_path, monkeypatch, capsys) -> None:  # type: ignore[no-untyped-def]
    cache = tmp_path / "cache"
    monkeypatch.setenv("POWERHEAD_CACHE", str(cache))
    path = tmp_path / "built.toml"
    path.write_text(head_file.dumps(HEAD, joints=ASB.joints), encoding="utf-8")
    argv = ["check", "--head", str(path), "--method", "certified", "--as-built-levels", "5",
            "--max-seconds", "0.5", "--q", "0.6", "0.6", "0.6"]  # fmt: skip
    assert main(argv) == 4
    err = capsys.readouterr().err
    assert "--max-seconds 0.5" in err and "no property of the head" in err
    assert not list(cache.glob("as_built_certified_*"))
    with pytest.raises(MemoryStopped, match="--max-memory 1 "):
        prove_as_built(ASB, levels=2, max_memory_mb=1.0)
