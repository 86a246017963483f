"""Leg-space coordinates (s, r, γ) of three leg lengths, shared by the certified check's forms.

s = (q1 + q2 + q3)/3, d_i = q_i − s, ρ² = Σ d_i², r = ρ/√(3/2) (the amplitude of the
three-phase deviation, ≈ a·sin θ) and X = √(3/2)·d_1, so that cos γ = X/ρ (γ ≈ ψ).
"""

from __future__ import annotations

import math

#: √(3/2) and its inverse.
SQRT_3_2 = math.sqrt(1.5)
INV_SQRT_3_2 = 1.0 / math.sqrt(1.5)
