"""The fast paths of a long program through rs274: the compiled scan of the interpreter's output
against the regular expression, the program numbered at once against line by line, the moves
from the scanned numbers against the moves from the texts, and the guard's compiled way test
against numpy's."""

from __future__ import annotations

import random
import shutil
from pathlib import Path

import numpy as np
import pytest
from conftest import DATA

from powerhead.app.external.rs274 import (
    SCAN_BYTES,
    interpreter_output,
    numbered,
    parse_calls,
    parse_output,
    plain_numbered,
    scanned_calls,
)
from powerhead.exceptions import InputError
from powerhead.limits.paths.canonical import CanonicalCalls, program_from_calls

NC = DATA / "nc"
SAMPLES = Path("/usr/share/linuxcnc/ncfiles")
PROGRAMS = sorted(NC.glob("*.ngc")) + (sorted(SAMPLES.glob("*.ngc")) if SAMPLES.is_dir() else [])
TOOLS = {1: 0.0, 2: 50.0}

#: Lines the scan must read as the regular expression does, or leave to it.
ODD_LINES = [
    "    1 N.....  STRAIGHT_FEED(1.0000, 2.0000, 3.0000, 4.0000, 5.0000, 6.0000)",
    "   12 N7      STRAIGHT_TRAVERSE(-0.0000, 0.5000, -12.2500, 0.0000, 0.0000, 0.0000)",
    "   13 N8      ARC_FEED(1.0000, 2.0000, 0.0000, 0.0000, 1, 0.0000, 0.0000, 0.0000, 0.0000)",
    "\t14\tN9\tSTRAIGHT_FEED(1,2,3,4,5,6)\t ",
    "   15 N10     STRAIGHT_FEED(1.0000, 2.0000, 3.0000, 4.0000, 5.0000, 6.0000)\r",
    "   16 N11     STRAIGHT_FEED(1e3, 2.0000, 3.0000, 4.0000, 5.0000, 6.0000)",
    "   17 N12     STRAIGHT_FEED(+1.0, 2.0000, 3.0000, 4.0000, 5.0000, 6.0000)",
    "   18 N13     STRAIGHT_FEED(nan, 2.0000, 3.0000, 4.0000, 5.0000, 6.0000)",
    "   19 N14     STRAIGHT_FEED(1234567890123456.0, 2, 3, 4, 5, 6)",
    "   20 N15     STRAIGHT_FEED(12345678901234.5, 2, 3, 4, 5, 6)",
    "   21 N16     STRAIGHT_FEED()",
    "   22 N17     STRAIGHT_FEED(1, 2, 3, 4, 5, 6",
    "   23 N18     STRAIGHT_FEED(1, 2, 3) trailing",
    "   24 N19     STRAIGHT_FEED(1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13)",
    "   25 N20     STRAIGHT_FEED(1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12)",
    "   26 N21     STRAIGHT_FEED(1., .5, -.25, 0, 00.00, -0)",
    "   27 N٣      STRAIGHT_FEED(1, 2, 3, 4, 5, 6)",
    "   ٢8 N22     STRAIGHT_FEED(1, 2, 3, 4, 5, 6)",
    "   29 N23\x0b    STRAIGHT_FEED(1, 2, 3, 4, 5, 6)",
    "   30 N24     STRAIGHT_FEEDS(1, 2, 3, 4, 5, 6)",
    "   31 N25     straight_feed(1, 2, 3, 4, 5, 6)",
    '   32 N26     COMMENT("é) (\u2028 x")',
    "   33 N27     SET_FEED_RATE(3000.0000)",
    "   34 N1234567890123456789 STRAIGHT_FEED(1, 2, 3, 4, 5, 6)",
    "   35 N12a    STRAIGHT_FEED(1, 2, 3, 4, 5, 6)",
    "   36 N28     STRAIGHT_FEED(1, 2 ,3 , 4,5 , 6 )",
    "   37 N29     STRAIGHT_FEED(1, 2, 3, 4, 5, 6))",
    "   38 N30     STRAIGHT_FEED((1, 2, 3, 4, 5, 6)",
    "   39 N31     STRAIGHT_FEED(1, 2, 3, 4, 5, 6) (x)",
    "38 N32 STRAIGHT_FEED(1, 2, 3, 4, 5, 6)",
    "N33 STRAIGHT_FEED(1, 2, 3, 4, 5, 6)",
    "   40 N34  \u00a0 STRAIGHT_FEED(1, 2, 3, 4, 5, 6)",
    "   41 N35     STRAIGHT_FEED(1,, 3, 4, 5, 6)",
    "   42 N36     STRAIGHT_FEED(-, 2, 3, 4, 5, 6)",
    "   43 N37     STRAIGHT_FEED(1.2.3, 2, 3, 4, 5, 6)",
    "executing",
    "",
    "   44 N38     STRAIGHT_FEED(0.1000, 0.2000, 0.3000, 1e-5, 5.0000, 6.0000)",
]


def _same_calls(raw: bytes) -> CanonicalCalls:
    """The scan's calls of ``raw``, held to the regular expression's: the same lines, names and
    texts, and each number it parsed equal to Python's float of the text's piece."""
    scanned = scanned_calls(raw)
    regex = parse_calls(raw.decode("utf-8", errors="replace"))
    assert scanned.lines == regex.lines
    assert scanned.names == regex.names
    assert scanned.texts == regex.texts
    assert scanned.numbers is not None and scanned.counts is not None
    for r in np.flatnonzero(scanned.counts >= 0):
        floats = [float(x) for x in scanned.texts[r].split(",")]
        assert scanned.counts[r] == len(floats)
        got = scanned.numbers[r, : len(floats)]
        assert got.tolist() == floats and np.all(np.signbit(got) == np.signbit(floats))
        assert np.isnan(scanned.numbers[r, len(floats) :]).all()
    return scanned


def _same_program(calls: CanonicalCalls) -> None:
    """program_from_calls of the scanned columns, of the texts alone and of the calls one by
    one: the same arrays, notes and units (or the same error)."""
    texts_only = CanonicalCalls(calls.lines, calls.names, calls.texts)
    outcomes = []
    for given in (calls, texts_only, list(calls)):
        try:
            outcomes.append(program_from_calls(given, (1.0, 2.0, 3.0, 4.0, 5.0)))
        except InputError as exc:
            outcomes.append(str(exc))  # type: ignore[arg-type]
    first = outcomes[0]
    for other in outcomes[1:]:
        if isinstance(first, str):
            assert other == first
            continue
        assert not isinstance(other, str), other
        assert other.arrays.keys() == first.arrays.keys()
        for key, value in first.arrays.items():
            assert other.arrays[key].dtype == value.dtype, key
            np.testing.assert_array_equal(other.arrays[key], value, err_msg=key)
        assert other.unmodelled == first.unmodelled and other.units == first.units


@pytest.mark.skipif(shutil.which("rs274") is None, reason="make test installs linuxcnc-uspace")
@pytest.mark.parametrize("program", PROGRAMS, ids=[p.name for p in PROGRAMS])
def test_the_scan_reads_each_program_as_the_regular_expression(program: Path) -> None:
    """Every program of the suite and of LinuxCNC's samples that rs274 interprets: the scan's
    calls and numbers are the regular expression's, and so are the moves made from them."""
    try:
        raw = interpreter_output(program, TOOLS)
    except InputError:
        pytest.skip("rs274 refuses it (test_nc_linuxcnc_samples holds the message)")
    calls = _same_calls(raw)
    _same_program(calls)


def test_the_scan_leaves_every_odd_line_to_the_regular_expression() -> None:
    """Lines the scan cannot read completely (Unicode digits or spaces, control characters,
    exponents, signs, too many digits or numbers, unclosed or doubled parentheses) give the
    regular expression's calls; the plain ones are parsed, among them."""
    raw = ("\n".join(ODD_LINES) + "\n").encode("utf-8")
    calls = _same_calls(raw)
    parsed = {calls.lines[r] for r in np.flatnonzero(calls.counts >= 0)}  # type: ignore[operator]
    # N..... before any number is line 0, N12a carries the 27 before it
    assert parsed == {0, 7, 8, 9, 15, 20, 21, 27, 28, 32}, parsed
    assert {11, 12, 13, 14, 16, 19, 22, 24, 29, 30, 31, 35, 36, 37, 38} <= set(calls.lines)
    # one line at a time too: each odd line alone, and the output without its last newline
    for text in ODD_LINES:
        _same_calls(text.encode("utf-8"))
    _same_calls(raw[:-1])


def test_the_scan_parses_decimals_as_python_does() -> None:
    """10⁴ random decimals of 0 to 15 digits, either sign: each equal to float() of its text,
    bit for bit; a move's numbers go into the program unchanged."""
    rng = random.Random(11)
    lines = []
    for k in range(10_000):
        values = []
        for _ in range(6):
            digits = rng.randint(1, 15)
            decimals = rng.randint(0, digits)
            mantissa = rng.randrange(10**digits)
            text = str(mantissa).zfill(digits)
            text = text[: digits - decimals] + ("." + text[digits - decimals :] if decimals else "")
            values.append(("-" if rng.random() < 0.5 else "") + (text or "0"))
        lines.append(f"{k + 1:5d} N{k + 1:<5d} STRAIGHT_FEED({', '.join(values)})")
    calls = _same_calls(("\n".join(lines) + "\n").encode("ascii"))
    assert (calls.counts == 6).all()  # type: ignore[union-attr]
    _same_program(calls)


def test_a_long_output_is_scanned_once_numba_is_on() -> None:
    """parse_output scans an output of SCAN_BYTES and more once numba is on (numbers given),
    and reads a short one by the regular expression (none)."""
    from powerhead.kernels import switch_on

    switch_on()
    line = b"    5 N3     STRAIGHT_FEED(1.0000, 2.0000, 3.0000, 4.0000, 5.0000, 6.0000)\n"
    long = parse_output(line * (SCAN_BYTES // len(line) + 1))
    short = parse_output(line * 10)
    assert long.numbers is not None and short.numbers is None
    assert long.lines[:10] == short.lines and long.texts[:10] == short.texts


def test_a_plain_program_is_numbered_at_once_as_line_by_line() -> None:
    """plain_numbered gives numbered()'s text wherever it answers, and leaves every program
    with a line that needs a look (N words, O-words, slashes, %, carriage returns, lines near
    the interpreter's limit) to it."""
    texts = [p.read_text(encoding="utf-8", errors="replace") for p in PROGRAMS]
    plain = [
        "G21 G90\nG1 X1 Y2 F100\n\n   \n  G0 Z5\nM2\n",
        "G1 X1\n  \t\nM2",
        "\n\nG1 X1\n",
        " G1 X1 (a\u2028b)\nM2\n",
        "G1 X1 (form\x0cfeed)\nM2\n",
        "x" * 249 + "\n",  # N1 and a space: the 252 characters the interpreter reads
        "G1\n" * 9 + "y" * 248 + "\n",
        "(é comment)\nG1 X1\n",
    ]
    needs_look = [
        "x" * 250 + "\n",
        "G1\n" * 9 + "y" * 249 + "\n",
        "N10 G1 X1\n",
        "G1 X1\n  n20 G0 X2\n",
        "\u00a0N5 G1\n",
        "o100 call\n",
        "/G1 X1\n",
        "%\nG1\n%\n",
        "G1 X1\r\nM2\r\n",
        "",
    ]
    for text in plain:
        assert plain_numbered(text) == numbered(text), repr(text)
    for text in needs_look:
        assert plain_numbered(text) is None, repr(text)
    answered = 0
    for text in texts:
        fast = plain_numbered(text)
        if fast is not None:
            answered += 1
            assert fast == numbered(text)
    assert answered >= 10  # a real share of the programs takes the fast path


def test_the_guard_s_compiled_way_test_is_numpy_s() -> None:
    """MachineGuard.stops_on_way: the compiled pass over the four fractions of the way decides
    as the exact check's numpy form on the same leg triples, on legs near the limits moving
    every way (some leave, some stay)."""
    from powerhead.app.external.nc_check import machine_guard
    from powerhead.kernels import switch_on
    from powerhead.limits.paths.nc_program import _WAY_FRACTIONS
    from powerhead.limits.stores.axis_store import axis_limits_for
    from powerhead.robot.head import Head
    from powerhead.robot.machine import Machine

    switch_on()
    head = Head()
    guard = machine_guard(head, axis_limits_for(head, Machine()))
    rng = np.random.default_rng(5)
    n = 4000
    legs = rng.uniform(head.limits.q_min, head.limits.q_max, (n, 3))
    speed = rng.normal(0.0, 0.2, (n, 3))
    reach = rng.uniform(0.0, 0.2, n)
    stops = guard.stops_on_way(legs, speed, reach)
    way = np.concatenate([legs + speed * (f * reach)[:, None] for f in _WAY_FRACTIONS])
    inside = np.asarray(guard.reference.margins(way).inside, dtype=bool)
    expected = ~inside.reshape(len(_WAY_FRACTIONS), n).all(axis=0)
    np.testing.assert_array_equal(stops, expected)
    assert 0.1 * n < stops.sum() < 0.9 * n
