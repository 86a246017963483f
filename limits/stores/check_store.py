"""Where a head's certified check comes from: the shipped one, a cache, or a fresh derivation.

Deriving and proving a certified check takes tens of seconds to minutes, so each (head, box)
result is kept: the paper's head's checks ship in ``powerhead/data/`` (a test re-derives them
and checks they are current), and the others are cached as JSON in the user cache directory:
``$POWERHEAD_CACHE`` if set, else ``$XDG_CACHE_HOME/powerhead``, else ``~/.cache/powerhead``.
An entry is keyed by a hash of the head description, the box and the check's code version (the
source of the fit, the proof and the check's arithmetic), so a change to any of them never
reuses a stale entry.

An entry binds what it was proven for: the head (its description), the box, its key and its
tables, under one hash. It is used only when that hash verifies, the head and box are the ones
asked for, its ``proven`` flag is set and a spot check holds: on :data:`SPOT_SAMPLES` seeded
poses it accepts no pose that the exact check rejects (a table edited with its hash recomputed,
or another head's entry, falsely accepts thousands of them). Anything else is ignored and
re-derived. The spot check is no proof; ``powerhead verify FILE`` re-runs the proof on a stored
check. A derivation that fails for the head (an empty workspace) is cached with its reason, so
that the next call says so at once; one stopped by its time or memory limit is not, since that
is no property of the head. :func:`provenance` tells where the check of a (head, box) came from
in this process.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from collections.abc import Callable
from functools import cache
from importlib import resources
from pathlib import Path
from typing import Any

from powerhead._atomic import write_text_atomic
from powerhead.exceptions import InputError, PowerheadError, ProofStopped
from powerhead.limits.checks.box import PAPER_BOX, OperatingBox
from powerhead.limits.checks.certified_check import CertifiedCheck
from powerhead.limits.checks.check import METHODS, Check
from powerhead.limits.checks.exact_check import ExactCheck
from powerhead.limits.checks.paper_check import PaperCheck
from powerhead.limits.checks.thresholds import is_paper_head
from powerhead.progress import progress_bar
from powerhead.robot import head_file
from powerhead.robot.head import Head
from powerhead.user_cache import cache_dir

#: Bump when the stored form changes; the code hash below covers the fit and the proof.
CHECK_VERSION = "5"
#: Seeded poses on which a loaded check must accept nothing that the exact check rejects.
SPOT_SAMPLES = 20_000

SHIPPED = {
    "whole": "certified_paper_whole.json",
    "paper_box": "certified_paper_box.json",
}

_MEMO: dict[str, CertifiedCheck] = {}


def code_version() -> str:
    """The stored form's version and a hash of the source of the fit and proof, the check and
    its compiled arithmetic."""
    return f"{CHECK_VERSION}:{_source_digest()}"


@cache
def _source_digest() -> str:
    """SHA-256 of the fit and proof, the check and its kernels, read once per process."""
    from powerhead.limits.certificate import cell_kernel, fit, proof
    from powerhead.limits.checks import certified_check, certified_kernel

    h = hashlib.sha256()
    for module in (fit, proof, cell_kernel, certified_check, certified_kernel):
        h.update(Path(str(module.__file__)).read_bytes())
    return h.hexdigest()[:16]


def cache_key(head: Head, box: OperatingBox) -> str:
    """The key of a (head, box) entry: the head's kinematics (its name and bodies aside: the
    check depends on neither), the box and the code version, hashed."""
    text = repr(head.kinematics()) + repr(box) + code_version()
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:20]


def check_hash(check: CertifiedCheck) -> str:
    """SHA-256 of a check's canonical JSON (its table and certificate): what the report names
    it by."""
    text = json.dumps(check.to_dict(), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def _box_form(box: OperatingBox) -> dict[str, float | None]:
    return {"z_min": box.z_min, "z_max": box.z_max, "theta_max": box.theta_max}


def binding_hash(entry: dict[str, object]) -> str:
    """SHA-256 over what an entry binds: its key, head, box and check, canonical JSON."""
    bound = {k: entry.get(k) for k in ("version", "key", "head", "box", "check")}
    text = json.dumps(bound, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def shipped_name(head: Head, box: OperatingBox) -> str | None:
    if not is_paper_head(head):
        return None
    if box.is_whole_workspace:
        return SHIPPED["whole"]
    if box == PAPER_BOX:
        return SHIPPED["paper_box"]
    return None


_ORIGIN: dict[str, dict[str, object]] = {}


def provenance(head: Head, box: OperatingBox | None = None) -> dict[str, object]:
    """Where this process got the certified check of (head, box): ``source`` ("shipped",
    "cache" or "proved in this run"), its ``hash`` and, for a cache entry, its ``path``; empty
    when it has not been asked for yet."""
    return dict(_ORIGIN.get(cache_key(head, box or OperatingBox()), {}))


def _same_head(text: object, head: Head) -> bool:
    """Whether a stored head description has ``head``'s geometry and limits (its name and
    bodies aside: the certified check depends on neither)."""
    if not isinstance(text, str):
        return False
    try:
        stored = head_file.loads(text)
    except (ValueError, PowerheadError):
        return False
    return stored.same_kinematics(head)


def entry_of(stored: object, head: Head, box: OperatingBox, key: str | None) -> CertifiedCheck:
    """The check of a stored entry made for ``head`` and ``box`` (and ``key``, when given).

    Raises:
        CertificationError: saying what does not hold (version, binding hash, head, box, key,
            proven flag, spot check).
    """
    from powerhead.exceptions import CertificationError

    def no(why: str) -> CertificationError:
        return CertificationError(f"stored check refused: {why}")

    if not isinstance(stored, dict) or stored.get("version") != CHECK_VERSION:
        raise no(f"not a stored check of version {CHECK_VERSION}")
    if stored.get("binding") != binding_hash(stored):
        raise no("its binding hash does not match its key, head, box and tables")
    if key is not None and stored.get("key") != key:
        raise no("its key is another head's, box's or code version's")
    if not _same_head(stored.get("head"), head):
        raise no("it was made for another head")
    if stored.get("box") != _box_form(box):
        raise no("it was made for another box")
    try:
        check = CertifiedCheck.from_dict(stored["check"])
    except (KeyError, TypeError, ValueError) as exc:
        raise no(f"its tables do not read ({exc})") from exc
    if stored.get("hash") != check_hash(check) or check.certificate.get("proven") is not True:
        raise no("its check is not marked proven, or its hash does not match")
    bad = spot_false_accepts(check, head, box)
    if bad:
        raise no(f"it accepts {bad} of {SPOT_SAMPLES} seeded poses that the exact check rejects")
    return check


def spot_false_accepts(check: CertifiedCheck, head: Head, box: OperatingBox) -> int:
    """How many of :data:`SPOT_SAMPLES` seeded poses ``check`` accepts and the exact check of
    (head, box) rejects: 0 for a proven check of them."""
    from powerhead.limits.checks.evaluation import draw

    q = draw(head, SPOT_SAMPLES, seed=20261217).q
    return int((check.inside(q) & ~ExactCheck(head, box).inside(q)).sum())


def _verified(
    stored: object, head: Head, box: OperatingBox, key: str | None
) -> CertifiedCheck | None:
    """The check of a stored entry, or None when :func:`entry_of` refuses it."""
    from powerhead.exceptions import CertificationError

    try:
        return entry_of(stored, head, box, key)
    except CertificationError:
        return None


def _read(path: Path) -> object:
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None


def certified_check_for(
    head: Head,
    box: OperatingBox | None = None,
    progress: Callable[[float, str], None] | None = None,
    max_seconds: float | None = None,
    max_memory_mb: float | None = None,
) -> CertifiedCheck:
    """The certified check of ``head`` over ``box`` (default: the whole workspace): shipped,
    cached (verified) or derived and proven now, within ``max_seconds`` (the derivation's
    time budget; default :attr:`~powerhead.limits.certificate.fit.FitSettings.total_seconds`).

    A derivation reports to ``progress`` (the fraction of the proof's domain settled, and a
    line of text); without one it shows a progress bar on a terminal's stderr.

    Raises:
        CertificationError: no certified check exists for them (at once when that failure is
            cached).
        ProofStopped: the derivation ran out of its time budget (not cached: more time may
            prove it).
        MemoryStopped: the derivation passed ``max_memory_mb`` of resident memory (default
            :attr:`~powerhead.limits.certificate.fit.FitSettings.max_memory_mb`; not cached).
        InputError: ``max_seconds`` is not a positive number of seconds, or ``max_memory_mb``
            of MB.
    """
    from powerhead.exceptions import CertificationError

    if max_seconds is not None and not (math.isfinite(max_seconds) and max_seconds > 0):
        raise InputError("max_seconds", max_seconds, "must be a number of seconds > 0")
    if max_memory_mb is not None and not (math.isfinite(max_memory_mb) and max_memory_mb > 0):
        raise InputError("max_memory_mb", max_memory_mb, "must be a number of MB > 0")
    box = box or OperatingBox()
    if not box.is_whole_workspace:
        from powerhead.limits.checks.thresholds import require_feasible

        require_feasible(head, box)
    key = cache_key(head, box)
    if key in _MEMO:
        return _MEMO[key]
    name = shipped_name(head, box)
    check: CertifiedCheck | None = None
    origin: dict[str, object] = {}
    if name is not None:
        data = resources.files("powerhead").joinpath("data", name)
        if data.is_file():
            check = _verified(json.loads(data.read_text(encoding="utf-8")), head, box, None)
            origin = {"source": "shipped", "path": f"powerhead/data/{name}"}
    cached = cache_dir() / f"certified_{key}.json"
    if check is None and cached.is_file():
        stored = _read(cached)
        if isinstance(stored, dict) and stored.get("key") == key and "failure" in stored:
            raise CertificationError(f"{stored['failure']} (cached in {cached})")
        check = _verified(stored, head, box, key)
        origin = {"source": "cache", "path": str(cached)}
    if check is None:
        from powerhead.limits.certificate.fit import settings_for
        from powerhead.limits.certificate.proof import derive_certified_check  # scipy: only here

        fit = settings_for(box)
        if max_seconds is not None:
            fit = dataclasses.replace(
                fit, total_seconds=max_seconds, max_seconds=min(fit.max_seconds, max_seconds)
            )
        if max_memory_mb is not None:
            fit = dataclasses.replace(fit, max_memory_mb=max_memory_mb)
        try:
            if progress is None:
                with progress_bar(1000, f"proving {head.name!r}", unit="‰ of poses") as bar:
                    check = derive_certified_check(head, box, fit, progress=proof_progress(bar))
            else:
                check = derive_certified_check(head, box, fit, progress=progress)
        except ProofStopped:
            raise  # its time or memory ran out: no property of the head, so not cached
        except CertificationError as exc:
            _store(cached, {"version": CHECK_VERSION, "key": key, "failure": str(exc)})
            raise
        _store(cached, stored_form(check, head, box, key))
        origin = {"source": "proved in this run", "path": str(cached)}
    origin["hash"] = check_hash(check)
    _ORIGIN[key] = origin
    _MEMO[key] = check
    return check


def proof_progress(bar: Any) -> Callable[[float, str], None]:
    """A proof's progress on a tqdm ``bar`` of 1000 (‰ of the domain settled, so tqdm's
    estimate of the time left follows the settled fraction), its cells in the postfix."""

    def show(fraction: float, text: str) -> None:
        bar.update(int(1000 * fraction) - bar.n)
        bar.set_postfix_str(text, refresh=False)

    return show


def _store(path: Path, entry: dict[str, object]) -> None:
    try:
        write_text_atomic(path, json.dumps(entry))
    except OSError:
        pass  # a read-only home is no reason to fail; the result is still returned


def stored_form(
    check: CertifiedCheck, head: Head, box: OperatingBox, key: str | None = None
) -> dict[str, object]:
    """The JSON form of a check of (head, box) as shipped (no key) or cached (keyed): the head's
    description, the box, the check and its hash, bound by :func:`binding_hash`."""
    out: dict[str, object] = {
        "version": CHECK_VERSION,
        "key": key,
        "head": head_file.dumps(head),
        "box": _box_form(box),
        "hash": check_hash(check),
        "check": check.to_dict(),
    }
    out["binding"] = binding_hash(out)
    return out


def check_for(
    method: str,
    head: Head,
    box: OperatingBox | None = None,
    max_seconds: float | None = None,
    max_memory_mb: float | None = None,
) -> Check:
    """The check called ``method`` ("exact", "paper" or "certified") for ``head`` over ``box``
    (default: the whole Table 1 workspace; the paper's check takes the paper's box then); a
    certified check that must be derived gets ``max_seconds`` (see :func:`certified_check_for`)."""
    box = box or OperatingBox()
    if method == "exact":
        return ExactCheck(head, box)
    if method == "paper":
        return PaperCheck.for_head(head, box)
    if method == "certified":
        return certified_check_for(head, box, max_seconds=max_seconds, max_memory_mb=max_memory_mb)
    raise InputError("method", method, f"must be one of {', '.join(METHODS)}")


def drawing_checks(
    head: Head,
    box: OperatingBox,
    max_seconds: float | None = None,
    max_memory_mb: float | None = None,
) -> dict[str, Check]:
    """The paper's, the certified and the exact check of the drawing ``head`` over ``box``
    (:func:`check_for`), by the names the evaluation of a head as built reports them under
    (:func:`~powerhead.limits.checks.evaluation.evaluate_as_built`)."""
    from powerhead.limits.checks.evaluation import DRAWING_EXACT

    names = {"paper": "paper", "certified": "certified", "exact": DRAWING_EXACT}
    return {
        name: check_for(method, head, box, max_seconds, max_memory_mb)
        for method, name in names.items()
    }
