"""A second module with functions named as in core_subset_cases.py (for the translator's keys)."""

from __future__ import annotations

from powerhead.kernels import kernel


@kernel
def _twin(p, q1):  # type: ignore[no-untyped-def]
    """The other module's _twin: q1 + 2."""
    return q1 + 2.0


@kernel
def powerhead_twin(p, q1):  # type: ignore[no-untyped-def]
    """A public function whose name core_subset_cases.py uses too."""
    return q1
