"""An evaluator of Structured Text as blark parses it: the tests run powerhead's ST exports.

blark (the TwinCAT grammar, an Earley parser) turns an ST file into a tree of dataclasses;
this module evaluates that tree with IEC 61131-3's meanings, so that the functions the files
declare can be called from Python and their decisions held to powerhead's own. It knows the
forms the exports use and refuses anything else (:class:`STError`):

- FUNCTIONs with VAR_INPUT (by value), VAR_IN_OUT (by reference), VAR and VAR CONSTANT;
- DINT and LREAL scalars, arrays of a declared type or ``ARRAY[lo..hi] OF LREAL`` with
  initialisers; the function's value is the variable named as the function;
- assignment, IF/ELSIF/ELSE, FOR (bounds inclusive), CASE on integers, EXIT, RETURN;
- + − × ÷ and MOD (÷ of two DINTs truncates toward zero), comparisons, AND, OR, NOT, unary minus;
- SQRT, SIN, COS, ASIN, ATAN, ABS, TRUNC, DINT_TO_LREAL and SEL(G, IN0, IN1).

LREAL arithmetic is IEEE double as in a PLC: a square root of a negative number, 0/0 and the
like give NaN or ±inf instead of Python's exceptions.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import blark.transform as tf


class STError(Exception):
    """A form of Structured Text this evaluator does not know."""


@dataclass
class _Box:
    """One variable's storage (shared with the caller for VAR_IN_OUT)."""

    v: Any


class _Return(Exception):
    pass


class _Exit(Exception):
    pass


def _div(a: Any, b: Any) -> Any:
    if isinstance(a, int) and isinstance(b, int):
        if b == 0:
            raise STError("DINT division by zero")
        q = abs(a) // abs(b)
        return q if (a >= 0) == (b >= 0) else -q
    a, b = float(a), float(b)
    if b == 0.0:
        if a == 0.0 or math.isnan(a):
            return math.nan
        return math.copysign(math.inf, a) * math.copysign(1.0, b)
    return a / b


def _mul(a: Any, b: Any) -> Any:
    if isinstance(a, int) and isinstance(b, int):
        return a * b
    a, b = float(a), float(b)
    if (math.isinf(a) and b == 0.0) or (math.isinf(b) and a == 0.0):
        return math.nan
    return a * b


def _ieee(fn: Callable[[float], float]) -> Callable[[Any], float]:
    def safe(x: Any) -> float:
        try:
            return fn(float(x))
        except (ValueError, OverflowError):
            return math.nan

    return safe


def _trunc(x: Any) -> int:
    return int(float(x))


_BUILTINS: dict[str, Callable[..., Any]] = {
    "SQRT": _ieee(math.sqrt),
    "SIN": _ieee(math.sin),
    "COS": _ieee(math.cos),
    "ASIN": _ieee(math.asin),
    "ATAN": _ieee(math.atan),
    "ABS": abs,
    "TRUNC": _trunc,
    "DINT_TO_LREAL": float,
    "SEL": lambda g, in0, in1: in1 if g else in0,
}

_BINARY: dict[str, Callable[[Any, Any], Any]] = {
    "+": lambda a, b: a + b,
    "-": lambda a, b: a - b,
    "*": _mul,
    "/": _div,
    "MOD": lambda a, b: a - _div(a, b) * b,
    "<": lambda a, b: a < b,
    "<=": lambda a, b: a <= b,
    ">": lambda a, b: a > b,
    ">=": lambda a, b: a >= b,
    "=": lambda a, b: a == b,
    "<>": lambda a, b: a != b,
    "AND": lambda a, b: bool(a) and bool(b),
    "OR": lambda a, b: bool(a) or bool(b),
}


@dataclass(frozen=True)
class _Var:
    """A declared variable: its section, its type name and, for arrays, bounds and values."""

    section: str
    type_name: str
    bounds: tuple[int, int] | None = None
    init: tuple[Any, ...] | None = None


def _number(node: Any) -> Any:
    if isinstance(node, tf.Integer):
        return int(str(node.value))
    if isinstance(node, tf.Real):
        return float(str(node.value))
    if isinstance(node, tf.UnaryOperation) and str(node.op) == "-":
        return -_number(node.expr)
    raise STError(f"not a constant: {node}")


def _initialisers(node: Any) -> list[Any]:
    """The values of an array initialiser, in order. blark's grammar reads ``[a, b, c]``
    ambiguously (``b, c`` may come back as one nested bare list); every reading means the
    same values."""
    out: list[Any] = []
    for e in node.elements:
        if e.count is not None:
            raise STError("repeated initialisers n(v)")
        item = e.element
        out += _initialisers(item) if isinstance(item, tf.ArrayInitialization) else [_number(item)]
    return out


def _bounds(spec: Any) -> tuple[int, int]:
    if len(spec.subranges) != 1:
        raise STError("only one-dimensional arrays")
    sub = spec.subranges[0]
    return _number(sub.start), _number(sub.stop)


class Program:
    """The functions and array types of one ST source, callable by name."""

    def __init__(self, source: tf.SourceCode) -> None:
        self.types: dict[str, tuple[int, int]] = {}
        self.functions: dict[str, tf.Function] = {}
        self.vars: dict[str, dict[str, _Var]] = {}
        for item in source.items:
            if isinstance(item, tf.DataTypeDeclaration):
                decl = item.declaration
                if isinstance(decl, tf.ArrayTypeDeclaration):
                    self.types[str(decl.name)] = _bounds(decl.init.spec)
                elif isinstance(decl, tf.StructureTypeDeclaration):
                    continue  # a record type: functions using it are not evaluated here
                else:
                    raise STError(f"type declaration {type(decl).__name__}")
            elif isinstance(item, tf.Function):
                name = str(item.name)
                if name in self.functions:
                    raise STError(f"function {name} declared twice")
                self.functions[name] = item
            else:
                raise STError(f"top-level {type(item).__name__}")

    def _declarations(self, fn: tf.Function) -> dict[str, _Var]:
        name = str(fn.name)
        if name in self.vars:
            return self.vars[name]
        out: dict[str, _Var] = {}
        for block in fn.declarations:
            if isinstance(block, tf.InputDeclarations):
                section = "input"
            elif isinstance(block, tf.InputOutputDeclarations):
                section = "in_out"
            elif isinstance(block, tf.FunctionVariableDeclarations):
                attrs = str(block.attrs or "")
                section = "constant" if "CONSTANT" in attrs.upper() else "var"
            else:
                raise STError(f"declaration block {type(block).__name__}")
            for item in block.items:
                for declared in item.variables:
                    var = str(getattr(declared, "variable", declared).name)
                    out[var] = self._variable(section, item)
        self.vars[name] = out
        return out

    def _variable(self, section: str, item: Any) -> _Var:
        init = item.init
        if isinstance(item, tf.ArrayVariableInitDeclaration):
            values = None
            if init.value is not None:
                values = tuple(_initialisers(init.value))
            return _Var(section, "LREAL", _bounds(init.spec), values)
        spec = getattr(init, "spec", None)
        type_name = str(getattr(spec, "type", spec))
        if type_name in self.types:
            return _Var(section, "LREAL", self.types[type_name])
        if type_name not in ("DINT", "LREAL"):
            raise STError(f"variable type {type_name}")
        return _Var(section, type_name)

    # -- calls -----------------------------------------------------------------------------

    def call(self, name: str, **args: Any) -> Any:
        """Call function ``name`` with its parameters by name; arrays are Python lists (a
        VAR_IN_OUT list is updated in place). Returns the function's value."""
        boxes = {k: (v if isinstance(v, _Box) else _Box(v)) for k, v in args.items()}
        return self._call(name, boxes)

    def _call(self, name: str, args: dict[str, _Box]) -> Any:
        fn = self.functions.get(name)
        if fn is None:
            raise STError(f"call of undeclared function {name}")
        decl = self._declarations(fn)
        ret_type = str(fn.return_type.type.type)
        env: dict[str, _Box] = {name: _Box(0 if ret_type == "DINT" else 0.0)}
        for var, d in decl.items():
            if d.section == "input":
                if var not in args:
                    raise STError(f"{name}: input {var} not given")
                value = args[var].v
                env[var] = _Box(float(value) if d.type_name == "LREAL" else int(value))
            elif d.section == "in_out":
                if var not in args:
                    raise STError(f"{name}: in-out {var} not given")
                box = args[var]
                if d.bounds is not None and len(box.v) != d.bounds[1] - d.bounds[0] + 1:
                    raise STError(f"{name}: {var} holds {len(box.v)} values, declared {d.bounds}")
                env[var] = box
            elif d.bounds is not None:
                n = d.bounds[1] - d.bounds[0] + 1
                values = list(d.init) if d.init is not None else [0.0] * n
                if len(values) != n:
                    raise STError(f"{name}: {var} initialised with {len(values)} of {n} values")
                env[var] = _Box(values)
            else:
                env[var] = _Box(0 if d.type_name == "DINT" else 0.0)
        unknown = set(args) - {v for v, d in decl.items() if d.section in ("input", "in_out")}
        if unknown:
            raise STError(f"{name}: unknown parameters {sorted(unknown)}")
        frame = _Frame(self, name, env, decl)
        try:
            frame.statements(fn.body)
        except _Return:
            pass
        return env[name].v


class _Frame:
    def __init__(self, prog: Program, name: str, env: dict[str, _Box], decl: dict[str, _Var]):
        self.prog, self.name, self.env, self.decl = prog, name, env, decl

    def box(self, var: str) -> _Box:
        if var not in self.env:
            raise STError(f"{self.name}: undeclared variable {var}")
        return self.env[var]

    def statements(self, body: Any) -> None:
        for st in body.statements if body is not None else ():
            self.statement(st)

    def statement(self, st: Any) -> None:
        if isinstance(st, tf.AssignmentStatement):
            value = self.expr(st.expression)
            for target in st.variables:
                self.assign(target, value)
        elif isinstance(st, tf.IfStatement):
            if self.expr(st.if_expression):
                self.statements(st.statements)
                return
            for clause in st.else_ifs:
                if self.expr(clause.if_expression):
                    self.statements(clause.statements)
                    return
            if st.else_clause is not None:
                self.statements(st.else_clause.statements)
        elif isinstance(st, tf.ForStatement):
            if st.step is not None:
                raise STError("FOR with BY")
            var = str(st.control.name)
            lo, hi = int(self.expr(st.from_)), int(self.expr(st.to))
            box = self.box(var)
            box.v = lo
            try:
                while box.v <= hi:
                    self.statements(st.statements)
                    box.v += 1
            except _Exit:
                pass
        elif isinstance(st, tf.CaseStatement):
            value = self.expr(st.expression)
            for case in st.cases:
                if any(_number(m) == value for m in case.matches):
                    self.statements(case.statements)
                    return
            if st.else_clause is not None:
                self.statements(st.else_clause.statements)
        elif isinstance(st, tf.ReturnStatement):
            raise _Return
        elif isinstance(st, tf.ExitStatement):
            raise _Exit
        else:
            raise STError(f"{self.name}: statement {type(st).__name__}")

    def assign(self, target: Any, value: Any) -> None:
        if isinstance(target, tf.SimpleVariable):
            var = str(target.name)
            box = self.box(var)
            kind = self.decl[var].type_name if var in self.decl else None
            if var == self.name:
                kind = "DINT" if isinstance(box.v, int) else "LREAL"
            box.v = float(value) if kind == "LREAL" else int(value)
        elif isinstance(target, tf.MultiElementVariable):
            arr, idx = self.element(target)
            arr[idx] = float(value)
        else:
            raise STError(f"{self.name}: assignment to {type(target).__name__}")

    def element(self, node: tf.MultiElementVariable) -> tuple[list[Any], int]:
        var = str(node.name.name)
        if len(node.elements) != 1 or not isinstance(node.elements[0], tf.SubscriptList):
            raise STError(f"{self.name}: element access {node}")
        (sub,) = node.elements[0].subscripts
        d = self.decl[var]
        assert d.bounds is not None
        idx = int(self.expr(sub))
        if not d.bounds[0] <= idx <= d.bounds[1]:
            raise STError(f"{self.name}: {var}[{idx}] outside {d.bounds}")
        return self.box(var).v, idx - d.bounds[0]

    def expr(self, node: Any) -> Any:
        if isinstance(node, tf.Integer | tf.Real):
            return _number(node)
        if isinstance(node, tf.ParenthesizedExpression):
            return self.expr(node.expr)
        if isinstance(node, tf.SimpleVariable):
            return self.box(str(node.name)).v
        if isinstance(node, tf.MultiElementVariable):
            arr, idx = self.element(node)
            return arr[idx]
        if isinstance(node, tf.UnaryOperation):
            op, value = str(node.op).upper(), self.expr(node.expr)
            if op == "-":
                return -value
            if op == "NOT":
                return not value
            raise STError(f"unary {op}")
        if isinstance(node, tf.BinaryOperation):
            op = str(node.op).upper()
            if op not in _BINARY:
                raise STError(f"operator {op}")
            return _BINARY[op](self.expr(node.left), self.expr(node.right))
        if isinstance(node, tf.FunctionCall):
            return self.call(node)
        raise STError(f"{self.name}: expression {type(node).__name__}")

    def call(self, node: tf.FunctionCall) -> Any:
        name = str(node.name.name)
        if name in _BUILTINS:
            return _BUILTINS[name](*(self.expr(p.value) for p in node.parameters))
        args: dict[str, _Box] = {}
        callee = self.prog.functions.get(name)
        if callee is None:
            raise STError(f"{self.name}: call of undeclared function {name}")
        decl = self.prog._declarations(callee)
        positional = [p for p in node.parameters if p.name is None]
        if positional and len(node.parameters) != len(positional):
            raise STError(f"{name}: mixed formal and informal parameters")
        inputs = [v for v, d in decl.items() if d.section in ("input", "in_out")]
        for i, p in enumerate(node.parameters):
            var = str(p.name.name) if p.name is not None else inputs[i]
            if decl[var].section == "in_out":
                if not isinstance(p.value, tf.SimpleVariable):
                    raise STError(f"{name}: in-out {var} needs a variable")
                args[var] = self.box(str(p.value.name))
            else:
                args[var] = _Box(self.expr(p.value))
        return self.prog._call(name, args)


def parse(text: str, filename: str = "export.st") -> Program:
    """Parse ``text`` with blark and return its :class:`Program` (STError on a parse error)."""
    import blark.parse as bp

    result = bp.parse_source_code(text, fn=filename)
    if result.exception is not None:
        raise STError(f"blark cannot parse {filename}: {result.exception}")
    return Program(result.transform())
