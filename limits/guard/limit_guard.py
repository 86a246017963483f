"""LimitGuard: the real-time limit protection, fed one sample (t, q1, q2, q3) at a time.

Each sample gets a state:

- ``OK``: inside, with every margin beyond the warning band;
- ``WARN``: inside, but within ``warn_band`` of a limit (the paper's preventive zone);
- ``LIMIT``: outside, or about to leave: the legs, moved on by their braking distance
  v²/(2·deceleration) at the current speed, are outside;
- ``FAULT``: the sample cannot be judged (never reported as OK): NaN or inf, a length outside
  the physical stroke (with a tolerance), a jump faster than ``max_leg_speed``, time not
  advancing (going backwards, or a repeated timestamp: a stale sample), or an FK that does not
  converge (exact method).

With the state come the margins and, for each leg, the directions of motion that lead back
inside (or keep it inside), so a head at a limit can always be driven out of it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

from powerhead.exceptions import InputError
from powerhead.limits.checks.check import Check

State = Literal["OK", "WARN", "LIMIT", "FAULT"]
_ALL_FREE: dict[str, tuple[str, ...]] = {f"q{i}": ("+", "-") for i in (1, 2, 3)}


@dataclass(frozen=True)
class GuardConfig:
    """Settings of a LimitGuard.

    Attributes:
        warn_band: margin (m, or rad for angle rows of the exact check) below which an inside
            sample is WARN.
        max_leg_speed: fastest credible leg speed, m/s; faster jumps are FAULT.
        deceleration: braking deceleration of a leg, m/s².
        stroke_tolerance: how far outside [q_min, q_max] a reading may be before it is not a
            physical length any more (FAULT rather than LIMIT), m.
        probe: leg displacement used to find the directions back inside, m.
        stuck_samples: when the legs repeat the previous reading bit for bit this many times in
            a row while time advances, the sensor is taken as frozen (FAULT). 0, the default, never does: a head
            at rest reads identical legs too, and only the machine knows whether it should be
            moving, so a controller that commands motion should set it (e.g. to the samples of
            the longest legitimate dwell without motion plus one).
    """

    warn_band: float = 0.005
    max_leg_speed: float = 0.5
    deceleration: float = 2.0
    stroke_tolerance: float = 0.002
    probe: float = 1e-4
    stuck_samples: int = 0

    def __post_init__(self) -> None:
        if (
            isinstance(self.stuck_samples, bool)
            or not isinstance(self.stuck_samples, int)
            or self.stuck_samples < 0
        ):
            raise InputError(
                "stuck_samples", self.stuck_samples, "must be a whole number >= 0 (0: off)"
            )
        for name in ("warn_band", "max_leg_speed", "deceleration", "stroke_tolerance", "probe"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise InputError(name, value, "must be a finite number > 0")
        if not self.probe < self.warn_band:
            raise InputError(
                "probe", self.probe, f"must be smaller than warn_band = {self.warn_band!r}"
            )


@dataclass(frozen=True)
class GuardResult:
    """The verdict on one sample.

    Attributes:
        state: OK, WARN, LIMIT or FAULT.
        reason: why (empty for OK).
        margin: the smallest margin (m or rad), NaN for FAULT.
        margins: every margin by name.
        directions: per leg ("q1".."q3"), the motions that lead (back) inside: a subset of
            {"+", "-"}; empty when neither does.
    """

    state: State
    reason: str
    margin: float
    margins: dict[str, float] = field(default_factory=dict)
    directions: dict[str, tuple[str, ...]] = field(default_factory=dict)


class LimitGuard:
    """Stateful guard around any :class:`~powerhead.limits.checks.check.Check` (see the module
    docstring); the certified or the exact check protects a machine, the paper's does not."""

    def __init__(
        self,
        check: Check,
        q_min: float,
        q_max: float,
        config: GuardConfig | None = None,
    ) -> None:
        self.check = check
        self.q_min, self.q_max = q_min, q_max
        self.config = config or GuardConfig()
        self._last_t: float | None = None
        self._last_q: tuple[float, float, float] | None = None
        self._repeats = 0

    def reset(self) -> None:
        """Forget the previous sample (e.g. after a deliberate stop)."""
        self._last_t = None
        self._last_q = None
        self._repeats = 0

    def _margins(self, q1: float, q2: float, q3: float) -> tuple[dict[str, float], bool]:
        """(margins, inside) of one sample; no margins when the check could not judge it."""
        result = self.check.evaluate(q1, q2, q3)
        if not result.converged:
            return {}, False
        return dict(result.margins), result.inside

    def _fault(self, reason: str) -> GuardResult:
        return GuardResult("FAULT", reason, math.nan)

    def step(
        self,
        t: float,
        q1: float,
        q2: float,
        q3: float,
        v: tuple[float, float, float] | None = None,
    ) -> GuardResult:
        """Judge one sample at time ``t`` (s) with legs (m) and optional leg speeds (m/s)."""
        cfg = self.config
        q = (q1, q2, q3)
        if v is not None and len(v) != 3:
            return self._fault(f"leg speeds {v!r}: give three, one per leg (m/s)")
        values = (t, *q, *(v or ()))
        if not all(isinstance(x, int | float) and math.isfinite(x) for x in values):
            return self._fault(f"non-finite input {values}")
        tol = cfg.stroke_tolerance
        for i, qi in enumerate(q):
            if not self.q_min - tol <= qi <= self.q_max + tol:
                return self._fault(
                    f"q{i + 1} = {qi!r} m is not a physical length "
                    f"(stroke [{self.q_min}, {self.q_max}] m ± {tol} m)"
                )
        last_t, last_q = self._last_t, self._last_q
        if last_t is not None and last_q is not None:
            dt = t - last_t
            if dt < 0.0:
                return self._fault(f"time went backwards ({last_t!r} s -> {t!r} s)")
            if dt == 0.0:
                return self._fault(f"stale sample (timestamp {t!r} s repeated)")
            jump = max(abs(a - b) for a, b in zip(q, last_q, strict=True))
            if jump > cfg.max_leg_speed * dt + 1e-9:
                return self._fault(
                    f"legs jumped {jump:.4g} m in {dt:.4g} s (max {cfg.max_leg_speed} m/s)"
                )
            self._repeats = self._repeats + 1 if q == last_q else 0
            if cfg.stuck_samples and self._repeats >= cfg.stuck_samples:
                self._last_t = t
                return self._fault(
                    f"legs repeated {self._repeats} times unchanged: the sensor looks frozen"
                )
            if v is None:
                v = tuple((a - b) / dt for a, b in zip(q, last_q, strict=True))  # type: ignore[assignment]
        self._last_t, self._last_q = t, q
        margins, inside = self._margins(*q)
        if not margins:
            return self._fault("forward kinematics did not converge")
        margin = min(margins.values())
        # Beyond the warning band (far wider than the probe) every motion keeps it inside.
        free = inside and margin >= cfg.warn_band
        directions = _ALL_FREE if free else self._directions(q, margin)
        if not inside:
            return GuardResult("LIMIT", "outside the protected set", margin, margins, directions)
        if v is not None:
            ahead = tuple(
                qi + math.copysign(vi * vi / (2.0 * cfg.deceleration), vi)
                for qi, vi in zip(q, v, strict=True)
            )
            _, still_inside = self._margins(*ahead)
            if not still_inside:
                return GuardResult(
                    "LIMIT", "would leave within the braking distance", margin, margins, directions
                )
        if margin < cfg.warn_band:
            worst = min(margins, key=lambda k: margins[k])
            return GuardResult(
                "WARN", f"within {cfg.warn_band} of {worst}", margin, margins, directions
            )
        return GuardResult("OK", "", margin, margins, directions)

    def _directions(
        self, q: tuple[float, float, float], margin: float
    ) -> dict[str, tuple[str, ...]]:
        out: dict[str, tuple[str, ...]] = {}
        h = self.config.probe
        for i in range(3):
            allowed = []
            for sign, label in ((1.0, "+"), (-1.0, "-")):
                moved = list(q)
                moved[i] += sign * h
                m, inside = self._margins(*moved)
                if m and (inside or min(m.values()) > margin):
                    allowed.append(label)
            out[f"q{i + 1}"] = tuple(allowed)
        return out
