"""Controller code for a check: C99 and IEC 61131-3 Structured Text from one expression source.

The paper's check is first written as a small program (:func:`paper_program`)
of statements over double-precision expressions, with every operation parenthesised in the
order the Python implementation evaluates it. Two printers render that one program as C and as
Structured Text, so the three agree bit for bit (the C must be compiled without contracting
a*b + c into FMA: the file says ``#pragma STDC FP_CONTRACT OFF`` for compilers that honour it;
with GCC use ``-std=c99``, which sets ``-ffp-contract=off``).

The C exposes ``int powerhead_check(double q1, double q2, double q3)``: 1 inside, 0 outside
(and 0 for NaN), with no allocation and no libm call but ``sqrt``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Union

from powerhead.exceptions import InputError
from powerhead.limits.checks.paper_check import PaperCheck

# -- user text in generated files ---------------------------------------------------------------

#: The characters of a user's text (a head name) that may appear in a generated file: no quote,
#: backslash, asterisk, dollar, backtick, semicolon or line break, so it can close no comment
#: (C ``*/``, Structured Text ``*)``), string or HAL/INI line, and starts no code.
_LABEL_CHARS = frozenset(
    "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789 _.,:+-=()[]#%/@"
)
#: The longest label written.
LABEL_LENGTH = 60


def label(text: str) -> str:
    """``text`` as it may appear in a generated file (a comment, a title string): each other
    character becomes ``_``, and a long text is cut (ending in ``...``)."""
    safe = "".join(c if c in _LABEL_CHARS else "_" for c in text)
    return safe if len(safe) <= LABEL_LENGTH else safe[: LABEL_LENGTH - 3] + "..."


# -- the expression source ----------------------------------------------------------------------


@dataclass(frozen=True)
class Num:
    value: float


@dataclass(frozen=True)
class Var:
    name: str


@dataclass(frozen=True)
class Bin:
    op: str  # + - * /
    a: Expr
    b: Expr


@dataclass(frozen=True)
class Cmp:
    op: str  # <= < >= >
    a: Expr
    b: Expr


@dataclass(frozen=True)
class All:
    terms: tuple[Expr, ...]


@dataclass(frozen=True)
class Sqrt:
    a: Expr


@dataclass(frozen=True)
class Abs:
    a: Expr


Expr = Union[Num, Var, Bin, Cmp, All, Sqrt, Abs]  # noqa: UP007


@dataclass(frozen=True)
class Let:
    name: str
    value: Expr


@dataclass(frozen=True)
class RejectUnless:
    cond: Expr


@dataclass(frozen=True)
class Select:
    """if cond_0 {body_0} else if cond_1 {...} else {otherwise}."""

    branches: tuple[tuple[Expr, tuple[Stmt, ...]], ...]
    otherwise: tuple[Stmt, ...]


@dataclass(frozen=True)
class When:
    cond: Expr
    body: tuple[Stmt, ...]


@dataclass(frozen=True)
class ReturnIf:
    cond: Expr


Stmt = Union[Let, RejectUnless, Select, When, ReturnIf]  # noqa: UP007


@dataclass(frozen=True)
class Program:
    name: str
    doc: str
    variables: tuple[str, ...]
    body: tuple[Stmt, ...]


def _v(name: str) -> Var:
    return Var(name)


def _add(a: Expr, b: Expr) -> Bin:
    return Bin("+", a, b)


def _sub(a: Expr, b: Expr) -> Bin:
    return Bin("-", a, b)


def _mul(a: Expr, b: Expr) -> Bin:
    return Bin("*", a, b)


def paper_program(check: PaperCheck) -> Program:
    """The paper's Q/Q' check as a program (the arithmetic of PaperCheck.evaluate)."""
    t = check.thresholds
    q1, q2, q3 = _v("q1"), _v("q2"), _v("q3")
    total = _v("total")
    body: tuple[Stmt, ...] = (
        Let("total", _add(_add(q1, q2), q3)),
        ReturnIf(
            All(
                (
                    Cmp("<=", Num(t.Q_min), total),
                    Cmp("<=", total, Num(t.Q_max)),
                    Cmp("<=", Abs(_sub(q1, q2)), Num(t.Qp_max)),
                    Cmp("<=", Abs(_sub(q2, q3)), Num(t.Qp_max)),
                    Cmp("<=", Abs(_sub(q3, q1)), Num(t.Qp_max)),
                )
            )
        ),
    )
    doc = (
        f"paper Q/Q' check: Q_min {t.Q_min!r}, Q_max {t.Q_max!r}, Q'_max {t.Qp_max!r} ({t.source})"
    )
    return Program("powerhead_check", doc, ("total",), body)


# -- printers -------------------------------------------------------------------------------------


def _c_num(x: float) -> str:
    if not math.isfinite(x):
        raise InputError("constant", x, "a generated check's constants must be finite")
    text = repr(float(x))
    return text if any(ch in text for ch in ".en") else text + ".0"


def _st_num(x: float) -> str:
    text = repr(float(x))
    if "e" in text:
        mant, exp = text.split("e")
        if "." not in mant:
            mant += ".0"
        text = f"{mant}E{exp}"
    elif "." not in text:
        text += ".0"
    return text


def _c_expr(e: Expr) -> str:
    if isinstance(e, Num):
        return _c_num(e.value)
    if isinstance(e, Var):
        return e.name
    if isinstance(e, Bin):
        return f"({_c_expr(e.a)} {e.op} {_c_expr(e.b)})"
    if isinstance(e, Cmp):
        return f"({_c_expr(e.a)} {e.op} {_c_expr(e.b)})"
    if isinstance(e, All):
        return "(" + " && ".join(_c_expr(x) for x in e.terms) + ")"
    if isinstance(e, Sqrt):
        return f"sqrt({_c_expr(e.a)})"
    if isinstance(e, Abs):
        inner = _c_expr(e.a)
        return f"(({inner}) < 0.0 ? -({inner}) : ({inner}))"
    raise TypeError(e)


def _c_stmts(stmts: tuple[Stmt, ...], indent: str) -> list[str]:
    out: list[str] = []
    for st in stmts:
        if isinstance(st, Let):
            out.append(f"{indent}{st.name} = {_c_expr(st.value)};")
        elif isinstance(st, RejectUnless):
            out.append(f"{indent}if (!{_c_expr(st.cond)}) return 0;")
        elif isinstance(st, ReturnIf):
            out.append(f"{indent}return {_c_expr(st.cond)} ? 1 : 0;")
        elif isinstance(st, When):
            out.append(f"{indent}if {_c_expr(st.cond)} {{")
            out += _c_stmts(st.body, indent + "    ")
            out.append(f"{indent}}}")
        elif isinstance(st, Select):
            for k, (cond, body) in enumerate(st.branches):
                out.append(f"{indent}{'if' if k == 0 else '} else if'} {_c_expr(cond)} {{")
                out += _c_stmts(body, indent + "    ")
            out.append(f"{indent}}} else {{" if st.branches else f"{indent}{{")
            out += _c_stmts(st.otherwise, indent + "    ")
            out.append(f"{indent}}}")
    return out


def render_c(program: Program) -> str:
    """C99 source of a program."""
    decl = ", ".join(program.variables)
    lines = [
        f"/* {program.doc}",
        " * Generated by powerhead export-check. Returns 1 inside, 0 outside (0 for NaN).",
        " * Compile with -std=c99 (no FMA contraction), link with -lm. */",
        "#include <math.h>",
        "#if !defined(__GNUC__) || defined(__clang__)",
        "#pragma STDC FP_CONTRACT OFF /* GCC: -std=c99 turns contraction off */",
        "#endif",
        "",
        f"int {program.name}(double q1, double q2, double q3)",
        "{",
        f"    double {decl};",
    ]
    lines += [f"    {v} = 0.0;" for v in program.variables]
    lines += _c_stmts(program.body, "    ")
    lines.append("}")
    return "\n".join(lines) + "\n"


def _st_expr(e: Expr) -> str:
    if isinstance(e, Num):
        return _st_num(e.value)
    if isinstance(e, Var):
        return e.name
    if isinstance(e, Bin):
        return f"({_st_expr(e.a)} {e.op} {_st_expr(e.b)})"
    if isinstance(e, Cmp):
        return f"({_st_expr(e.a)} {e.op} {_st_expr(e.b)})"
    if isinstance(e, All):
        return "(" + " AND ".join(_st_expr(x) for x in e.terms) + ")"
    if isinstance(e, Sqrt):
        return f"SQRT({_st_expr(e.a)})"
    if isinstance(e, Abs):
        return f"ABS({_st_expr(e.a)})"
    raise TypeError(e)


def _st_stmts(stmts: tuple[Stmt, ...], indent: str, name: str) -> list[str]:
    out: list[str] = []
    for st in stmts:
        if isinstance(st, Let):
            out.append(f"{indent}{st.name} := {_st_expr(st.value)};")
        elif isinstance(st, RejectUnless):
            out.append(f"{indent}IF NOT {_st_expr(st.cond)} THEN")
            out.append(f"{indent}    {name} := FALSE;")
            out.append(f"{indent}    RETURN;")
            out.append(f"{indent}END_IF;")
        elif isinstance(st, ReturnIf):
            out.append(f"{indent}{name} := {_st_expr(st.cond)};")
            out.append(f"{indent}RETURN;")
        elif isinstance(st, When):
            out.append(f"{indent}IF {_st_expr(st.cond)} THEN")
            out += _st_stmts(st.body, indent + "    ", name)
            out.append(f"{indent}END_IF;")
        elif isinstance(st, Select):
            for k, (cond, body) in enumerate(st.branches):
                out.append(f"{indent}{'IF' if k == 0 else 'ELSIF'} {_st_expr(cond)} THEN")
                out += _st_stmts(body, indent + "    ", name)
            if st.branches:
                out.append(f"{indent}ELSE")
                out += _st_stmts(st.otherwise, indent + "    ", name)
                out.append(f"{indent}END_IF;")
            else:
                out += _st_stmts(st.otherwise, indent, name)
    return out


def render_st(program: Program) -> str:
    """IEC 61131-3 Structured Text of a program (a FUNCTION returning BOOL)."""
    lines = [
        f"(* {program.doc} *)",
        "(* Generated by powerhead export-check. TRUE inside, FALSE outside (FALSE for NaN). *)",
        f"FUNCTION {program.name} : BOOL",
        "VAR_INPUT",
        "    q1, q2, q3 : LREAL;",
        "END_VAR",
        "VAR",
        f"    {', '.join(program.variables)} : LREAL;",
        "END_VAR",
        f"{program.name} := FALSE;",
    ]
    lines += _st_stmts(program.body, "", program.name)
    lines.append("END_FUNCTION")
    return "\n".join(lines) + "\n"
