"""Controller code for a check: C99 and IEC 61131-3 Structured Text from one expression source.

A check is first written as a small program (:func:`certified_program`, :func:`paper_program`)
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
from powerhead.limits.checks.certified_check import CertifiedCheck
from powerhead.limits.checks.leg_space import INV_SQRT_3_2, SQRT_3_2
from powerhead.limits.checks.paper_check import PaperCheck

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


def certified_program(check: CertifiedCheck) -> Program:
    """The certified check as a program (the arithmetic of the certified kernel, check_kernels.certified_one)."""
    q = [_v("q1"), _v("q2"), _v("q3")]
    lo, hi = Num(check.q_min), Num(check.q_max)
    knots = check.s_knots
    segs = check.segments()
    degree = check.degree
    coef_names = [f"c{j}" for j in range(degree + 1)]
    dcoef_names = [f"dc{j}" for j in range(degree + 1)]

    def seg_body(g: dict[str, object]) -> tuple[Stmt, ...]:
        stmts: list[Stmt] = [
            Let("s0", Num(float(g["s0"]))),  # type: ignore[arg-type]
            Let("inv_w", Num(float(g["inv_w"]))),  # type: ignore[arg-type]
            Let("ri0", Num(float(g["ri"]))),  # type: ignore[arg-type]
            Let("dri", Num(float(g["dri"]))),  # type: ignore[arg-type]
        ]
        for j in range(degree + 1):
            stmts.append(Let(coef_names[j], Num(float(g["c"][j]))))  # type: ignore[index]
            stmts.append(Let(dcoef_names[j], Num(float(g["dc"][j]))))  # type: ignore[index]
        return tuple(stmts)

    s = _v("s")
    branches = tuple(
        (Cmp(">=", s, Num(knots[k])), seg_body(segs[k])) for k in range(len(segs) - 1, 0, -1)
    )
    t = _v("t")
    bound_init: Expr = _add(_v(coef_names[-1]), _mul(t, _v(dcoef_names[-1])))
    body: list[Stmt] = [
        RejectUnless(
            All(tuple(term for qi in q for term in (Cmp("<=", lo, qi), Cmp("<=", qi, hi))))
        ),
        Let("s", Bin("/", _add(_add(q[0], q[1]), q[2]), Num(3.0))),
        RejectUnless(All((Cmp("<=", Num(knots[0]), s), Cmp("<=", s, Num(knots[-1]))))),
        Select(branches, seg_body(segs[0])),
        Let("t", _mul(_sub(s, _v("s0")), _v("inv_w"))),
        Let("ri", _add(_v("ri0"), _mul(t, _v("dri")))),
        Let("d1", _sub(q[0], s)),
        Let("d2", _sub(q[1], s)),
        Let("d3", _sub(q[2], s)),
        Let(
            "rho2",
            _add(
                _add(_mul(_v("d1"), _v("d1")), _mul(_v("d2"), _v("d2"))), _mul(_v("d3"), _v("d3"))
            ),
        ),
        Let("r2", Bin("/", _v("rho2"), Num(1.5))),
        Let("rho", Sqrt(_v("rho2"))),
        When(
            Cmp(">", _v("ri"), Num(0.0)),
            (RejectUnless(Cmp(">=", _v("r2"), _mul(_v("ri"), _v("ri")))),),
        ),
        Let("c3", Num(0.0)),
        When(
            Cmp(">", _v("rho"), Num(0.0)),
            (
                Let("x", _mul(Num(SQRT_3_2), _v("d1"))),
                Let(
                    "c3",
                    Bin(
                        "/",
                        _mul(
                            _v("x"),
                            _sub(
                                _mul(_mul(Num(4.0), _v("x")), _v("x")), _mul(Num(3.0), _v("rho2"))
                            ),
                        ),
                        _mul(_v("rho2"), _v("rho")),
                    ),
                ),
            ),
        ),
        Let("bound", bound_init),
    ]
    for j in range(degree - 1, -1, -1):
        body.append(
            Let(
                "bound",
                _add(
                    _add(_v(coef_names[j]), _mul(t, _v(dcoef_names[j]))),
                    _mul(_v("c3"), _v("bound")),
                ),
            )
        )
    body.append(ReturnIf(Cmp("<=", _mul(_v("rho"), Num(INV_SQRT_3_2)), _v("bound"))))
    variables = (
        "s", "s0", "inv_w", "ri0", "dri", *coef_names, *dcoef_names,
        "t", "ri", "d1", "d2", "d3", "rho2", "r2", "rho", "c3", "x", "bound",
    )  # fmt: skip
    doc = (
        f"powerhead certified check: {len(knots)} knots, degree {degree} in cos 3γ, "
        f"slack {check.slack:g} m; proven: {check.certificate.get('proven', False)}"
    )
    return Program("powerhead_check", doc, variables, tuple(body))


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
