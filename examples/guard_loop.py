"""A servo loop with the certified LimitGuard: drive the head out until it stops, then back.

Run: .venv/bin/python examples/guard_loop.py
"""

from __future__ import annotations

import math

import numpy as np

import powerhead as ph


def main() -> None:
    head = ph.Head()
    guard = ph.LimitGuard(ph.certified_check_for(head), head.limits.q_min, head.limits.q_max)
    dt = 0.001  # a 1 kHz servo cycle
    # Tilt the tool at ψ = 0 from 30° towards 50°, 10°/s, at z_platform = 0.70 m.
    announced = False
    for k in range(3000):
        theta = math.radians(30.0 + 10.0 * k * dt)
        q = ph.leg_lengths(head, 0.70, theta, 0.0)[0]
        result = guard.step(k * dt, *map(float, q))
        if result.state == "FAULT":
            raise SystemExit(f"unexpected fault: {result.reason}")
        if result.state == "LIMIT" and not announced:
            # A controller would brake here; this one goes on to show the state outside.
            print(f"t = {k * dt:.3f} s, θ = {math.degrees(theta):.2f}°: LIMIT ({result.reason})")
            announced = True
        if result.reason == "outside the protected set":
            print(
                f"t = {k * dt:.3f} s, θ = {math.degrees(theta):.2f}°: outside; ways back: {result.directions}"
            )
            break
    else:
        raise SystemExit("the guard never stopped the head")
    # Move one leg in an allowed direction: the margin grows.
    leg = next(name for name, dirs in result.directions.items() if dirs)
    i = int(leg[1]) - 1
    moved = np.array(q, dtype=float)
    moved[i] += 1e-4 if "+" in result.directions[leg] else -1e-4
    after = guard.step((k + 1) * dt, *map(float, moved))
    print(f"after moving {leg}: {after.state}, margin {after.margin:.4g} (was {result.margin:.4g})")
    assert after.margin > result.margin


if __name__ == "__main__":
    main()
