"""Where a head's certified check comes from: the shipped one, a cache, or a fresh derivation.

Deriving and proving a certified check takes tens of seconds, so each (head, box) result is
kept: the paper's head's checks ship in ``powerhead/data/`` (a test re-derives them and checks
they are current), and others are cached as JSON under ``$POWERHEAD_CACHE`` (default
``~/.cache/powerhead``), keyed by a hash of the head description, the box and the code version.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Callable
from importlib import resources
from pathlib import Path

from powerhead._atomic import write_text_atomic
from powerhead.exceptions import InputError
from powerhead.limits.checks.box import PAPER_BOX, OperatingBox
from powerhead.limits.checks.certified_check import CertifiedCheck
from powerhead.limits.checks.check import Check
from powerhead.limits.checks.exact_check import ExactCheck
from powerhead.limits.checks.paper_check import PaperCheck
from powerhead.limits.checks.thresholds import is_paper_head
from powerhead.robot import head_file
from powerhead.robot.head import Head

#: Bump when the fit or the proof changes, so that stale caches are not used.
CHECK_VERSION = "1"

SHIPPED = {
    "whole": "certified_paper_whole.json",
    "paper_box": "certified_paper_box.json",
}

_MEMO: dict[str, CertifiedCheck] = {}


def cache_key(head: Head, box: OperatingBox) -> str:
    text = head_file.dumps(head) + repr(box) + CHECK_VERSION
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:20]


def shipped_name(head: Head, box: OperatingBox) -> str | None:
    if not is_paper_head(head):
        return None
    if box.is_whole_workspace:
        return SHIPPED["whole"]
    if box == PAPER_BOX:
        return SHIPPED["paper_box"]
    return None


def cache_dir() -> Path:
    return Path(os.environ.get("POWERHEAD_CACHE", Path.home() / ".cache" / "powerhead"))


def certified_check_for(
    head: Head, box: OperatingBox | None = None, progress: Callable[[str], None] | None = None
) -> CertifiedCheck:
    """The certified check of ``head`` over ``box`` (default: the whole workspace)."""
    box = box or OperatingBox()
    if not box.is_whole_workspace:
        from powerhead.limits.checks.thresholds import require_feasible

        require_feasible(head, box)
    key = cache_key(head, box)
    if key in _MEMO:
        return _MEMO[key]
    name = shipped_name(head, box)
    check: CertifiedCheck | None = None
    if name is not None:
        data = resources.files("powerhead").joinpath("data", name)
        if data.is_file():
            stored = json.loads(data.read_text(encoding="utf-8"))
            if stored.get("version") == CHECK_VERSION:
                check = CertifiedCheck.from_dict(stored["check"])
    cached = cache_dir() / f"certified_{key}.json"
    if check is None and cached.is_file():
        try:
            stored = json.loads(cached.read_text(encoding="utf-8"))
            check = CertifiedCheck.from_dict(stored["check"])
        except (ValueError, KeyError):
            check = None
    if check is None:
        from powerhead.limits.certificate.proof import derive_certified_check  # scipy: only here

        check = derive_certified_check(head, box, progress=progress)
        try:
            write_text_atomic(cached, json.dumps(stored_form(check)))
        except OSError:
            pass  # a read-only home is no reason to fail; the check is still returned
    _MEMO[key] = check
    return check


def stored_form(check: CertifiedCheck) -> dict[str, object]:
    """The JSON form of a check as shipped or cached."""
    return {"version": CHECK_VERSION, "check": check.to_dict()}


#: The checks a user can choose by name.
METHODS = ("exact", "paper", "certified")


def check_for(method: str, head: Head, box: OperatingBox | None = None) -> Check:
    """The check called ``method`` ("exact", "paper" or "certified") for ``head`` over ``box``
    (default: the whole Table 1 workspace; the paper's check takes the paper's box then)."""
    box = box or OperatingBox()
    if method == "exact":
        return ExactCheck(head, box)
    if method == "paper":
        return PaperCheck.for_head(head, box)
    if method == "certified":
        return certified_check_for(head, box)
    raise InputError("method", method, f"must be one of {', '.join(METHODS)}")
