"""The Structured Text exports in a PLC tool's parser: blark parses each, the parsed paper, exact
and certified checks, and the exact check of a head as built (on its readings), decide as
powerhead's Python checks, and no two exports share a name.

blark (the TwinCAT grammar) is the parser; :mod:`tests.st_eval` evaluates its tree. Each parse
runs under a time limit. The certified check here is the shipped box check with every eighth
row of nodes (a valid table of the same form, unproven): blark takes about 20 ms per number.
"""

from __future__ import annotations

import dataclasses
import math
import multiprocessing
import os
import time
from concurrent.futures import Future, ProcessPoolExecutor
from functools import cache

import numpy as np
import pytest
from st_eval import Program, parse

from powerhead.limits.checks.as_built_check import AsBuiltExactCheck
from powerhead.limits.checks.box import PAPER_BOX
from powerhead.limits.checks.certified_check import CertifiedCheck
from powerhead.limits.checks.exact_check import ExactCheck
from powerhead.limits.checks.paper_check import PaperCheck
from powerhead.limits.controller.core_files import (
    as_built_check_st,
    certified_check_st,
    core_st,
    exact_check_st,
    paper_check_st,
)
from powerhead.limits.stores.check_store import certified_check_for
from powerhead.robot.as_built import AsBuiltHead
from powerhead.robot.head import paper_head

HEAD = paper_head()


def _as_built() -> AsBuiltHead:
    """The example's true head as built (build errors of tenths of a millimetre)."""
    from pathlib import Path

    from powerhead.robot import head_file

    examples = Path(__file__).resolve().parents[1] / "examples"
    return head_file.load_as_built(examples / "calibration" / "truth.toml")


#: The longest a parse of one export may take, s: a guard against a parse that blows up, not a
#: speed measurement (the core export takes about 25 s here alone, and 148 s was seen with the
#: machine's two cores busy with other work, which a 120 s limit failed).
PARSE_LIMIT_S = 600.0


def _coarse_certified() -> CertifiedCheck:
    full = certified_check_for(HEAD, PAPER_BOX)
    rows = range(0, full.n_s + 1, 8)
    return dataclasses.replace(
        full,
        ds=full.ds * 8,
        outer=tuple(full.outer[j] for j in rows),
        inner=tuple(full.inner[j] for j in rows),
    )


@cache
def _exports() -> dict[str, tuple[str, object]]:
    certified = _coarse_certified()
    return {
        "paper": (paper_check_st(PaperCheck.for_head(HEAD)), PaperCheck.for_head(HEAD)),
        "exact": (exact_check_st(HEAD), ExactCheck(HEAD)),
        "certified": (certified_check_st(certified), certified),
        "core": (core_st(HEAD), ExactCheck(HEAD)),
        "as_built": (as_built_check_st(_as_built()), AsBuiltExactCheck(_as_built())),
    }


def _timed_parse(text: str, filename: str) -> tuple[Program, float]:
    start = time.perf_counter()
    prog = parse(text, filename)
    return prog, time.perf_counter() - start


def _start_parses() -> tuple[ProcessPoolExecutor, dict[str, Future[tuple[Program, float]]]]:
    """Every export's parse, started when pytest collects this module, two at a time in forked
    processes (blark's parser is pure Python and takes 2 to 45 s an export), largest first:
    most of the suite runs on one core, so the parses run on the other while the tests before
    these run. Each parse is timed in its own process."""
    kinds = ("core", "certified", "as_built", "exact", "paper")
    texts = {kind: _exports()[kind][0] for kind in kinds}
    pool = ProcessPoolExecutor(2, mp_context=multiprocessing.get_context("fork"))
    jobs = {kind: pool.submit(_timed_parse, text, f"{kind}.st") for kind, text in texts.items()}
    pool.shutdown(wait=False)  # the jobs run on; the workers end with them
    return pool, jobs


# Alone, pytest runs the tests on one core, so the parses start at collection. Under
# pytest-xdist every worker collects this module and both cores are busy: the parses start
# when the worker that runs these tests first needs them.
_JOBS = None if os.environ.get("PYTEST_XDIST_WORKER") else _start_parses()[1]


@cache
def _all_parsed() -> dict[str, tuple[Program, float]]:
    """The parses :func:`_start_parses` began (or begins now)."""
    jobs = _JOBS if _JOBS is not None else _start_parses()[1]
    return {kind: job.result() for kind, job in jobs.items()}


def _parsed(kind: str) -> tuple[Program, float]:
    return _all_parsed()[kind]


def _legs(check: object, n: int) -> np.ndarray:
    """Random legs over the stroke, legs bisected onto the check's boundary, and NaN rows."""
    rng = np.random.default_rng(61131)
    lim = HEAD.limits
    q = rng.uniform(lim.q_min - 0.01, lim.q_max + 0.01, (n, 3))
    inside = check.inside(q)  # type: ignore[attr-defined]
    a, b = q[inside][: n // 8], q[~inside][: n // 8]
    m = min(len(a), len(b))
    a, b = a[:m], b[:m]
    for _ in range(40):  # bisect each pair onto the boundary
        mid = 0.5 * (a + b)
        ins = check.inside(mid)  # type: ignore[attr-defined]
        a = np.where(ins[:, None], mid, a)
        b = np.where(ins[:, None], b, mid)
    nan = np.array([[math.nan, 0.6, 0.6], [0.6, math.nan, 0.6], [0.6, 0.6, math.nan]])
    return np.vstack([q, a, b, nan])


ROOTS = {
    "paper": "powerhead_paper_check",
    "exact": "powerhead_exact_check",
    "certified": "powerhead_certified_check",
    "core": "powerhead_check_exact",
    "as_built": "powerhead_as_built_check_as_built",
}
#: The legs' parameter names: the drawing's checks take lengths, the head as built readings.
ARGS = {kind: ("r1", "r2", "r3") if kind == "as_built" else ("q1", "q2", "q3") for kind in ROOTS}


@pytest.mark.parametrize("kind", ["paper", "exact", "certified", "core", "as_built"])
def test_blark_parses_the_export_and_it_decides_as_python(kind: str) -> None:
    prog, seconds = _parsed(kind)
    assert seconds < PARSE_LIMIT_S, f"blark took {seconds:.0f} s on the {kind} export"
    _, check = _exports()[kind]
    n = 160 if kind in ("paper", "certified") else 48
    legs = _legs(check, n)
    want = check.inside(legs)  # type: ignore[attr-defined]
    got = np.array(
        [prog.call(ROOTS[kind], **dict(zip(ARGS[kind], q, strict=True))) for q in legs.tolist()]
    )
    assert set(np.unique(got)) <= {0, 1}
    assert want.any() and not want.all()
    np.testing.assert_array_equal(got == 1, want)


def test_core_margins_copy_the_public_array_in_and_out() -> None:
    """``powerhead_margins`` takes a 28-value array; its callees' type is longer, so the ST
    copies it: the values it leaves must be the Python margins (±inf written ±1.0E308)."""
    prog, _ = _parsed("core")
    q = (0.62, 0.64, 0.66)
    margins = [0.0] * 28
    code = prog.call("powerhead_margins", q1=q[0], q2=q[1], q3=q[2], margins=margins)
    result = ExactCheck(HEAD).evaluate(*q)
    assert code == (1 if result.inside else 0)
    values = np.array(list(result.margins.values()))
    values = np.where(np.isinf(values), np.sign(values) * 1e308, values)  # ST's ±inf
    assert np.isfinite(values).all() and values.size == 25
    np.testing.assert_allclose(margins[:25], values, rtol=0, atol=1e-12)


def test_exports_share_no_name_and_read_their_tables_once() -> None:
    names: dict[str, set[str]] = {}
    for kind in ROOTS:
        prog, _ = _parsed(kind)
        names[kind] = set(prog.functions) | set(prog.types)
        text, _ = _exports()[kind]
        assert max(len(line) for line in text.splitlines()) < 1000
        assert "ARRAY[*]" not in text and ":= [(" not in text and ", (-" not in text
    kinds = list(names)
    for i, a in enumerate(kinds):
        for b in kinds[i + 1 :]:
            assert not names[a] & names[b], (a, b, sorted(names[a] & names[b])[:5])
    text, _ = _exports()["certified"]
    values, counts = np.unique(_coarse_certified().ct, return_counts=True)
    once = [repr(float(v)) for v, c in zip(values, counts, strict=True) if c == 1 and v > 0.1]
    assert once and all(text.count(v) == 1 for v in once[:50])  # the table is written once
