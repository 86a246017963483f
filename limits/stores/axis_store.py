"""The exported machine's axis limits, kept in the user cache: deriving them takes a second.

``powerhead nc`` times every program with the world axes' limits of the machine
``export-linuxcnc`` writes (:func:`~powerhead.limits.paths.axis_limits.machine_axis_limits`).
An entry in the check store's cache directory is keyed by a hash of the head description, the
machine, the box, the longest tool and the source of the derivation; it is used only when its
key matches and every number has its shape and is finite (and the speeds and accelerations
positive), else it is derived again.
"""

from __future__ import annotations

import hashlib
import json
from functools import cache
from pathlib import Path

import numpy as np

from powerhead._atomic import write_text_atomic
from powerhead.limits.checks.box import OperatingBox
from powerhead.limits.paths import axis_limits
from powerhead.limits.paths.axis_limits import MAX_TOOL_MM, AxisLimits, machine_axis_limits
from powerhead.robot import head_file
from powerhead.robot.as_built import AsBuiltHead, built_only, drawing_of
from powerhead.robot.head import Head
from powerhead.robot.machine import Machine
from powerhead.user_cache import cache_dir

_FIELDS = ("lower", "upper", "velocity", "acceleration", "joint_speed", "joint_accel")


@cache
def _source_digest() -> str:
    return hashlib.sha256(Path(str(axis_limits.__file__)).read_bytes()).hexdigest()[:16]


def _key(head: Head | AsBuiltHead, machine: Machine, box: OperatingBox | None) -> str:
    built = built_only(head)
    joints = None if built is None else built.joints
    text = head_file.dumps(drawing_of(head), joints=joints)
    text += repr(machine) + repr(box) + repr(MAX_TOOL_MM) + _source_digest()
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:20]


def _valid(entry: object, key: str) -> AxisLimits | None:
    if not (isinstance(entry, dict) and entry.get("key") == key):
        return None
    try:
        arrays = {f: np.array(entry[f], dtype=float) for f in _FIELDS}
        gain = np.array(entry["gain"], dtype=float)
        samples = int(entry["samples"])
    except (KeyError, TypeError, ValueError):
        return None
    if any(a.shape != (5,) or not np.isfinite(a).all() for a in arrays.values()):
        return None
    if gain.shape != (5, 5) or not np.isfinite(gain).all():
        return None
    if not ((arrays["velocity"] > 0).all() and (arrays["acceleration"] > 0).all()):
        return None
    return AxisLimits(gain=gain, samples=samples, **arrays)


def axis_limits_for(
    head: Head | AsBuiltHead, machine: Machine, box: OperatingBox | None = None
) -> AxisLimits:
    """The exported machine's axis limits of ``head`` (the drawing, or a head as built), from
    the cache or derived (and kept)."""
    key = _key(head, machine, box)
    path = cache_dir() / f"axis_limits_{key}.json"
    try:
        stored = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        stored = None
    found = _valid(stored, key)
    if found is not None:
        return found
    limits = machine_axis_limits(head, machine, box)
    entry: dict[str, object] = {f: getattr(limits, f).tolist() for f in _FIELDS}
    entry.update(key=key, gain=limits.gain.tolist(), samples=limits.samples)
    try:
        write_text_atomic(path, json.dumps(entry))
    except OSError:
        pass  # a read-only cache is no reason to fail
    return limits
