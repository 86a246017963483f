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
inside (or keep it inside), so a head at a limit can always be driven out of it. Beyond the
warning band every direction is free. Within it, a direction is free when a probe step of the
leg that way stays inside or raises the smallest margin: the exact check predicts this to first
order from its margins' gradients (as the C core does), the other checks evaluate the probe
steps. The check judges the sample, the braking point and the directions in one call
(:meth:`~powerhead.limits.checks.check.Check.judge`).

The order of the tests is the controller's, written once in
:mod:`~powerhead.limits.guard.guard_kernel`: this class runs its
:func:`~powerhead.limits.guard.guard_kernel.sample_tests` (the faults and the previous
sample) and :func:`~powerhead.limits.guard.guard_kernel.judged_reason` (outside, braking,
warning band) as plain Python, and adds only the words of each reason and the call to its
check; the smallest margin is :mod:`powerhead.margin_rule`'s.
"""

from __future__ import annotations

import math
import operator
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Literal, cast

from powerhead.exceptions import InputError, InternalError
from powerhead.limits.checks.check import Check, MarginSummary
from powerhead.limits.guard import guard_kernel as gk
from powerhead.margin_rule import smallest_item

State = Literal["OK", "WARN", "LIMIT", "FAULT"]
_ALL_FREE: dict[str, tuple[str, ...]] = {f"q{i}": ("+", "-") for i in (1, 2, 3)}
#: Direction bits (bit 2i: leg i+1 "+", bit 2i+1: "-") as the directions mapping.
_FROM_BITS: list[dict[str, tuple[str, ...]]] = [
    {
        f"q{i + 1}": tuple(s for s, b in (("+", 2 * i), ("-", 2 * i + 1)) if bits >> b & 1)
        for i in range(3)
    }
    for bits in range(64)
]


@dataclass(frozen=True)
class GuardConfig:
    """Settings of a LimitGuard.

    Attributes:
        warn_band: length margin (m) below which an inside sample is WARN.
        warn_band_angle: angle margin (rad: the revolute, α and β rows, the box's tilt) below
            which an inside sample is WARN. Each margin is held to the band of its declared
            unit (:attr:`~powerhead.limits.checks.check.CheckResult.units`).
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
    warn_band_angle: float = 0.005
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
        names = ("warn_band", "warn_band_angle", "max_leg_speed", "deceleration",
                 "stroke_tolerance", "probe")  # fmt: skip
        for name in names:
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
    margins: Mapping[str, float] = field(default_factory=dict)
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
        cfg = self.config
        # Plain floats: the kernels' Python reads them faster than numpy's.
        self._g = gk.guard_vector(
            cfg.warn_band, cfg.warn_band_angle, cfg.max_leg_speed, cfg.deceleration,
            cfg.stroke_tolerance, cfg.probe, cfg.stuck_samples, q_min, q_max,
        ).tolist()  # fmt: skip
        self._state = [0.0] * gk.N_GUARD_STATE
        self._near = False
        #: The last margins' units and names, and their warning bands (:meth:`_bands_of`).
        self._bands_key: tuple[Mapping[str, str], list[str], list[float]] | None = None

    def reset(self) -> None:
        """Forget the previous sample (e.g. after a deliberate stop)."""
        gk.guard_reset.py_func(self._state)
        self._near = False

    def _fault(self, reason: str) -> GuardResult:
        return GuardResult("FAULT", reason, math.nan)

    def _fault_text(
        self,
        reason: int,
        t: float,
        q: tuple[float, float, float],
        v: tuple[float, float, float] | None,
        had_previous: bool,
        previous: tuple[float, tuple[float, ...]],
    ) -> str:
        """The words of a FAULT of :func:`~.guard_kernel.sample_tests`, with its values."""
        cfg = self.config
        last_t, last_q = previous
        if reason == gk.R_NONFINITE:
            return f"non-finite input {(t, *q, *(v or ()))}"
        if reason == gk.R_STROKE:
            tol = cfg.stroke_tolerance
            lo, hi = self.q_min - tol, self.q_max + tol
            i = next(k for k, qi in enumerate(q) if not lo <= qi <= hi)
            return (
                f"q{i + 1} = {q[i]!r} m is not a physical length "
                f"(stroke [{self.q_min}, {self.q_max}] m ± {tol} m)"
            )
        assert had_previous, reason
        if reason == gk.R_BACKWARDS:
            return f"time went backwards ({last_t!r} s -> {t!r} s)"
        if reason == gk.R_STALE:
            return f"stale sample (timestamp {t!r} s repeated)"
        if reason == gk.R_JUMP:
            jump = max(abs(a - b) for a, b in zip(q, last_q, strict=True))
            return f"legs jumped {jump:.4g} m in {t - last_t:.4g} s (max {cfg.max_leg_speed} m/s)"
        repeats = int(self._state[gk.ST_REPEATS])
        return f"legs repeated {repeats} times unchanged: the sensor looks frozen"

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
        # Steps 1 and 2 of the order, as the controller's guard takes them (one definition).
        state = self._state
        previous = (state[gk.ST_T], tuple(state[gk.ST_Q1 : gk.ST_Q3 + 1]))
        had_previous = state[gk.ST_HAVE] == 1.0
        w = [0.0, 0.0, 0.0, 0.0]
        speeds = (0.0, 0.0, 0.0) if v is None else tuple(v)
        # Plain floats: the tests compare first and divide only by a positive time step.
        reason = int(
            gk.sample_tests.py_func(
                self._g, state, t, q1, q2, q3, *speeds, 0 if v is None else 1, w
            )
        )
        if reason != gk.R_NONE:
            return self._fault(self._fault_text(reason, t, q, v, had_previous, previous))
        if w[3] == 1.0:
            v = (w[0], w[1], w[2])
        # One call judges the sample, its braking point and, when the previous sample was
        # within the warning band (this one likely is too), the directions back inside.
        ahead = self._ahead(q, v)
        result, judged, bits = self.check.judge(q1, q2, q3, ahead, cfg.probe if self._near else 0)
        if not result.converged:
            return self._fault("forward kinematics did not converge")
        margins, inside = result.margins, result.inside
        names, values = list(margins), list(map(float, margins.values()))
        worst, margin = smallest_item(margins, names, values)
        # Beyond the warning band (far wider than the probe) every motion keeps it inside.
        near_row = self._near_row(names, values, result.units, worst)
        free = inside and near_row is None
        self._near = not free
        if free:
            directions = _ALL_FREE
        else:
            if bits is None:  # not predicted (or not asked for): judge the probe steps too
                judged, bits = self.check.judge(q1, q2, q3, [*self._probes(q), *ahead], cfg.probe)[
                    1:
                ]
            directions = _FROM_BITS[bits] if bits is not None else self._directions(judged, margin)
        braking = 0 if v is not None and not judged[1][-1] else 1
        near = 0 if near_row is None else 1
        reason = int(gk.judged_reason.py_func(1 if inside else 0, braking, near))
        verdict = cast(State, gk.STATE_NAMES[gk.REASON_STATES[reason]])
        text = ""
        if reason == gk.R_WARN and near_row is not None:
            unit = result.units[near_row]
            text = f"within {self._band(unit)} {unit} of {near_row}"
        return GuardResult(verdict, text or gk.REASON_NAMES[reason], margin, margins, directions)

    def _band(self, unit: str) -> float:
        """The warning band of a margin in ``unit`` (m or rad)."""
        return self.config.warn_band_angle if unit == "rad" else self.config.warn_band

    def _near_row(
        self, names: list[str], values: list[float], units: Mapping[str, str], worst: str
    ) -> str | None:
        """A margin (``names``, ``values``) within its unit's warning band (the controller's
        :func:`~.guard_kernel.in_band` decides): the smallest, ``worst``, when it is, else
        the first that is; None when none is. Which one is found by the same comparison
        (m < band) of every row at once."""
        bands = self._bands_of(names, units)
        if gk.in_band.py_func(values, 0, bands, 0, len(names)) == 0:
            return None
        below = list(map(operator.lt, values, bands))
        first = names.index(worst) if worst in names else 0
        return names[first] if below[first] else names[below.index(True)]

    def _bands_of(self, names: list[str], units: Mapping[str, str]) -> list[float]:
        """The warning band of each margin of ``names`` by its unit in ``units``: kept for the
        next sample, whose check gives the same names and units (each step would otherwise
        look up 25 units again)."""
        key = self._bands_key
        if key is not None and key[0] is units and key[1] == names:
            return key[2]
        missing = [n for n in names if n not in units]
        if missing:
            raise InternalError(f"{self.check.name} check", missing, "declares no unit for them")
        bands = [self._band(units[n]) for n in names]
        self._bands_key = (units, names, bands)
        return bands

    def _ahead(
        self, q: tuple[float, float, float], v: tuple[float, float, float] | None
    ) -> list[tuple[float, float, float]]:
        """The legs moved on by their braking distance v²/(2·deceleration), when v is known."""
        if v is None:
            return []
        two_dec = 2.0 * self.config.deceleration
        (q1, q2, q3), (w1, w2, w3) = q, v
        return [
            (
                q1 + math.copysign(w1 * w1 / two_dec, w1),
                q2 + math.copysign(w2 * w2 / two_dec, w2),
                q3 + math.copysign(w3 * w3 / two_dec, w3),
            )
        ]

    def _probes(self, q: tuple[float, float, float]) -> list[tuple[float, float, float]]:
        """Each leg moved by ± the probe step: q1+, q1−, q2+, q2−, q3+, q3−."""
        h = self.config.probe
        q1, q2, q3 = q
        return [
            (q1 + h, q2, q3),
            (q1 - h, q2, q3),
            (q1, q2 + h, q3),
            (q1, q2 - h, q3),
            (q1, q2, q3 + h),
            (q1, q2, q3 - h),
        ]

    @staticmethod
    def _directions(judged: MarginSummary | None, margin: float) -> dict[str, tuple[str, ...]]:
        """Per leg, the probe steps that stay (or come back) inside or raise the smallest
        margin; ``judged`` holds the six probes first."""
        assert judged is not None
        converged, inside, smallest = (a.tolist() for a in judged)
        out: dict[str, tuple[str, ...]] = {}
        for i in range(3):
            allowed = []
            for j, label in ((2 * i, "+"), (2 * i + 1, "-")):
                if converged[j] and (inside[j] or smallest[j] > margin):
                    allowed.append(label)
            out[f"q{i + 1}"] = tuple(allowed)
        return out
