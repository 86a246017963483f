"""Where a head as built's certified check comes from: the user cache, or a fresh proof.

A certificate takes about 90 s to prove at the default resolution (0.5 mm cubes on the paper's
stroke), so it is kept in the user cache (:func:`as_built_certified_check`), keyed by the head
as built's parameter vector, the box, the resolution and the source of the proof, and bound to
that key by a hash. An entry is used only when the hash and key hold and a spot check on
:data:`SPOT_SAMPLES` seeded readings accepts none the exact check rejects. Anything else
(another head's entry, a truncated or edited file) is proven again.
"""

from __future__ import annotations

import hashlib
import io
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from powerhead.limits.certificate.as_built_proof import LEVELS, N0, prove_as_built
from powerhead.limits.certificate.fit import FitSettings
from powerhead.limits.checks.as_built_certified_check import (
    AsBuiltCertificate,
    AsBuiltCertifiedCheck,
)
from powerhead.limits.checks.box import OperatingBox
from powerhead.robot.as_built import AsBuiltHead

#: Seeded readings the spot check of a cached entry decides against the exact check.
SPOT_SAMPLES = 20_000


def _source_digest() -> str:
    """A digest of the proof's source: a changed proof never reuses a cached certificate."""
    from powerhead.limits.certificate import as_built_cell_kernel, as_built_proof
    from powerhead.limits.checks import as_built_kernel

    h = hashlib.sha256()
    for module in (as_built_cell_kernel, as_built_proof, as_built_kernel):
        h.update(Path(str(module.__file__)).read_bytes())
    return h.hexdigest()


def certificate_key(asb: AsBuiltHead, box: OperatingBox, n0: int, levels: int) -> str:
    """The cache key of a certificate: the head as built's parameter vector, the box, the
    resolution and the proof's source."""
    from powerhead.limits.checks.as_built_kernel import as_built_params
    from powerhead.limits.checks.exact_check import WORKING_MODE_THETA_MAX

    h = hashlib.sha256()
    h.update(as_built_params(asb, box, float(WORKING_MODE_THETA_MAX)).tobytes())
    h.update(f"{n0} {levels} ".encode())
    h.update(_source_digest().encode())
    return h.hexdigest()[:32]


def _content_hash(key: str, cert: AsBuiltCertificate) -> str:
    h = hashlib.sha256(key.encode())
    h.update(np.asarray(cert.lo, dtype=float).tobytes())
    h.update(f"{cert.size!r} {cert.n0} {cert.open_fraction!r}".encode())
    for keys in cert.inside:
        h.update(np.asarray(keys, dtype=np.int64).tobytes())
        h.update(b"|")
    return h.hexdigest()


def save_certificate(path: Path, key: str, cert: AsBuiltCertificate) -> None:
    """Write ``cert`` under ``key`` to ``path`` (NPZ, atomically)."""
    from powerhead._atomic import atomic_path

    arrays: dict[str, Any] = {f"level_{k}": v for k, v in enumerate(cert.inside)}
    arrays.update(
        key=np.array(key),
        hash=np.array(_content_hash(key, cert)),
        lo=cert.lo,
        size=np.array(cert.size),
        n0=np.array(cert.n0),
        cells=np.array(cert.cells, dtype=np.int64),
        open_fraction=np.array(cert.open_fraction),
        seconds=np.array(cert.seconds),
    )
    buffer = io.BytesIO()
    np.savez_compressed(buffer, **arrays)
    with atomic_path(path, suffix=".npz") as tmp:
        Path(tmp).write_bytes(buffer.getvalue())


def load_certificate(path: Path, key: str) -> AsBuiltCertificate | None:
    """The certificate stored in ``path`` under ``key``, or None when the file is missing,
    unreadable, made for another key, or its hash does not hold."""
    try:
        with np.load(path, allow_pickle=False) as data:
            if str(data["key"]) != key:
                return None
            levels = int(data["cells"].size)
            cert = AsBuiltCertificate(
                lo=np.asarray(data["lo"], dtype=float),
                size=float(data["size"]),
                n0=int(data["n0"]),
                inside=tuple(np.asarray(data[f"level_{k}"], dtype=np.int64) for k in range(levels)),
                cells=tuple(int(v) for v in data["cells"]),
                open_fraction=float(data["open_fraction"]),
                seconds=float(data["seconds"]),
            )
            stored_hash = str(data["hash"])
    except (OSError, KeyError, ValueError, EOFError, zipfile.BadZipFile):
        return None
    if stored_hash != _content_hash(key, cert):
        return None
    if any(np.any(np.diff(k) <= 0) for k in cert.inside):
        return None
    return cert


def spot_check_holds(asb: AsBuiltHead, box: OperatingBox, cert: AsBuiltCertificate) -> bool:
    """Whether ``cert`` accepts none of :data:`SPOT_SAMPLES` seeded readings (in its box)
    that the head as built's exact check rejects: no proof, a guard against an edited entry."""
    from powerhead.limits.checks.as_built_check import AsBuiltExactCheck

    rng = np.random.default_rng(20261221)
    rho = cert.lo[None, :] + cert.size * rng.random((SPOT_SAMPLES, 3))
    accepted = cert.accepts(rho)
    if not accepted.any():
        return True
    return bool(AsBuiltExactCheck(asb, box).inside(rho[accepted]).all())


def certificate_path(key: str) -> Path:
    """Where the certificate of ``key`` is kept: the user cache."""
    from powerhead.user_cache import cache_dir

    return cache_dir() / f"as_built_certified_{key}.npz"


def as_built_certified_check(
    asb: AsBuiltHead,
    box: OperatingBox | None = None,
    n0: int = N0,
    levels: int = LEVELS,
    progress: bool = True,
    max_seconds: float | None = None,
    max_memory_mb: float | None = None,
) -> AsBuiltCertifiedCheck:
    """The certified check of the head as built ``asb`` over ``box`` (default: the whole
    Table 1 workspace): from the user cache when a valid entry is there, else proven (about
    90 s at the default resolution) and cached; a proof stopped by ``max_seconds`` or
    ``max_memory_mb`` raises (:func:`~powerhead.limits.certificate.as_built_proof.
    prove_as_built`) and caches nothing."""
    box = box or OperatingBox()
    key = certificate_key(asb, box, n0, levels)
    path = certificate_path(key)
    cert = load_certificate(path, key) if path.exists() else None
    if cert is not None and not spot_check_holds(asb, box, cert):
        cert = None
    if cert is None:
        if max_memory_mb is None:  # the derivations' default limit
            max_memory_mb = FitSettings().max_memory_mb
        cert = _prove_with_bar(asb, box, n0, levels, progress, max_seconds, max_memory_mb)
        path.parent.mkdir(parents=True, exist_ok=True)
        save_certificate(path, key, cert)
    return AsBuiltCertifiedCheck(asb, cert, box)


def _prove_with_bar(
    asb: AsBuiltHead,
    box: OperatingBox,
    n0: int,
    levels: int,
    progress: bool,
    max_seconds: float | None,
    max_memory_mb: float | None,
) -> AsBuiltCertificate:
    if not progress:
        return prove_as_built(
            asb, box, n0, levels, max_seconds=max_seconds, max_memory_mb=max_memory_mb
        )
    from powerhead.progress import progress_bar

    with progress_bar(levels + 2, "proving the head as built's cubes", unit="level") as bar:

        def tell(level: int, cells: int, open_fraction: float) -> None:
            bar.set_postfix(cubes=cells, open=f"{100 * open_fraction:.3g}%")
            bar.update(1)

        return prove_as_built(
            asb, box, n0, levels, tell, max_seconds=max_seconds, max_memory_mb=max_memory_mb
        )
