"""The controller core: one Python source, rendered as C99 and as IEC 61131-3 Structured Text.

The exact check (:mod:`powerhead.limits.checks.exact_kernel`), the machine kinematics
(:mod:`powerhead.limits.paths.machine_kernel`), the guard step
(:mod:`powerhead.limits.guard.guard_kernel`) and the public functions
(:mod:`powerhead.limits.controller.core_api`) are written in the *core subset* of Python, which
numba compiles for Python and which this module translates, function by function, into C and
ST. The subset is:

- scalars are doubles, except loop variables, the parameters named in :data:`INT_PARAMS` and
  locals first assigned an int expression (int literals, ints combined by + − ×, int results);
- arrays are function parameters (pointers in C, ``VAR_IN_OUT ARRAY[*] OF LREAL`` in ST) or
  locals made by ``np.empty(N)`` with a constant N; the parameter vectors named in
  :data:`TABLES` become constant tables of the generated code, so they leave the signatures;
  the parameter ``st`` is the guard's state record (a C struct, an ST ``STRUCT``), indexed by
  constants;
- statements: assignment to a name or an element, ``if``/``elif``/``else``, ``for v in
  range(...)`` with ``break``, ``return`` of a value, and calls of core functions;
- expressions: + − × ÷, unary minus, comparisons, ``and``/``or``/``not``, ``a if c else b``,
  module constants, ``math.sqrt``, ``math.sin``, ``math.cos``, ``math.asin``, ``math.atan2``,
  ``math.isfinite``, ``math.inf``, ``math.nan``, ``abs`` and ``int`` (truncation toward zero:
  a C cast, ST ``TRUNC``).

Anything else is refused with the function and line, so a core function cannot silently mean
one thing in Python and another in C. Every operation is printed parenthesised in the order
Python evaluates it; the C must be compiled without contracting a·b + c into an FMA (GCC:
``-std=c99``, or ``-ffp-contract=off``).

Structured Text has no literal for infinity or NaN and no ``isfinite``: the ST renders ±inf as
±1.0E308, NaN as the sentinel −1.0E308 and ``isfinite(x)`` as ``ABS(x) < 1.0E308``, so a
non-finite input, or a sentinel, is never taken for a finite number; ``atan2`` is the helper
function ``ph_atan2`` built on ``ATAN``.
"""

from __future__ import annotations

import ast
import inspect
import math
import textwrap
import threading
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from powerhead.exceptions import CoreSubsetError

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


#: Parameter vectors that become constant tables of the generated code.
TABLES = ("p", "mc", "g", "ct")
#: Scalar parameters that are ints.
INT_PARAMS = frozenset(
    {
        "max_iter",
        "status",
        "has_v",
        "state",
        "reason",
        "node",
        "stride",
        "homed",
        "count",
        "first_row",
        "first_band",
    }
)
#: Int array parameters (pointers to int in C).
INT_ARRAYS = frozenset({"iters"})
#: The struct parameter: name, C/ST type name.
STRUCT_PARAM = "st"
STRUCT_TYPE = "powerhead_guard_state"

_MATH_C = {"sqrt": "sqrt", "sin": "sin", "cos": "cos", "asin": "asin", "atan2": "atan2"}
_MATH_ST = {"sqrt": "SQRT", "sin": "SIN", "cos": "COS", "asin": "ASIN", "atan2": "ph_atan2"}
_ST_RESERVED = frozenset(
    """abs and any array at bool by byte case constant date do dint dword else elsif end exit
    false for function if int lreal mod not of or real repeat return sint step struct then time
    to transition true type uint until var while word xor""".split()
)
ST_BIG = "1.0E308"
#: Held around ast.parse: in CPython 3.11 two threads parsing at once can fail with
#: "AST constructor recursion depth mismatch".
_PARSE_LOCK = threading.Lock()


@dataclass
class _Fn:
    """One parsed core function."""

    name: str  # the key: module and qualified name
    cname: str
    node: ast.FunctionDef
    glb: dict[str, Any]
    params: list[str]
    kinds: dict[str, str] = field(
        default_factory=dict
    )  # param -> double|int|array|iarray|struct|table
    local_types: dict[str, str] = field(default_factory=dict)  # name -> double|int
    local_arrays: dict[str, int] = field(default_factory=dict)
    ret: str = "int"
    written: set[str] = field(default_factory=set)
    doc: str = ""
    where: tuple[str, int] = ("", 1)
    short: str = ""  # the Python name, for comments

    def fail(self, node: ast.AST, what: str) -> CoreSubsetError:
        line = getattr(node, "lineno", 1) - 1 + self.where[1]
        return CoreSubsetError(f"core function {self.name}", f"{self.where[0]}:{line}", what)


def _names_read(node: ast.FunctionDef) -> set[str]:
    """The names a function's body refers to."""
    return {n.id for st in node.body for n in ast.walk(st) if isinstance(n, ast.Name)}


def _empty_locals(node: ast.FunctionDef) -> set[str]:
    """The locals a function makes by ``np.empty(N)``."""
    return {
        st.targets[0].id
        for st in ast.walk(node)
        if isinstance(st, ast.Assign)
        and isinstance(st.targets[0], ast.Name)
        and isinstance(st.value, ast.Call)
        and isinstance(st.value.func, ast.Attribute)
        and st.value.func.attr == "empty"
    }


def _py_func(obj: Any) -> Callable[..., Any] | None:
    fn = getattr(obj, "py_func", None)
    return fn if callable(fn) else None


class CoreProgram:
    """The core functions reachable from some public roots, parsed and typed."""

    def __init__(self, roots: Sequence[Any], tables: dict[str, np.ndarray]) -> None:
        self.tables = {k: np.asarray(v, dtype=float) for k, v in tables.items()}
        self.roots = [self._key(r) for r in roots]
        self.fns: dict[str, _Fn] = {}
        self.order: list[str] = []
        for r in roots:
            self._load(r)
        self._infer_kinds()
        self._check_array_arguments()
        # Callees first, so that a local assigned a call's result gets the callee's type.
        for name in self.callees_first():
            self._type_function(self.fns[name])
        self._infer_written()
        # Render every function once, so that anything outside the subset is refused here.
        for name in self.order:
            _CPrinter(self, self.fns[name]).body()
            _STPrinter(self, self.fns[name]).function()

    # -- loading -----------------------------------------------------------------------------

    @staticmethod
    def _key(obj: Any) -> str:
        """A function's key: its module and qualified name (two modules may each have a
        ``_smallest``; they are two functions)."""
        fn = _py_func(obj) or obj
        return f"{fn.__module__}.{fn.__qualname__}"

    def _cname(self, fn: Callable[..., Any], key: str) -> str:
        """The C name: ``powerhead_<x>`` for a public function, ``ph_<name>`` for the others;
        an internal name another function already has gets its module's name in it, and two
        public functions of one name are refused."""
        short = fn.__name__
        if short.startswith("powerhead_"):
            cname = short
        else:
            cname = "ph_" + short.lstrip("_")
        taken = {f.cname: f.name for f in self.fns.values()}
        if cname in taken and short.startswith("powerhead_"):
            raise CoreSubsetError(
                f"core function {key}", taken[cname], f"has the public name {cname} too"
            )
        if cname in taken:
            cname = f"ph_{fn.__module__.rsplit('.', 1)[-1]}_{short.lstrip('_')}"
        if cname in taken:
            raise CoreSubsetError(f"core function {key}", taken[cname], f"has the C name {cname}")
        return cname

    def _load(self, obj: Any) -> None:
        fn = _py_func(obj)
        if fn is None:
            raise CoreSubsetError("core root", obj, "must be a numba-compiled core function")
        name = self._key(fn)
        if name in self.fns:
            return
        lines, first = inspect.getsourcelines(fn)
        with _PARSE_LOCK:  # CPython 3.11's ast.parse is not safe from several threads at once
            tree = ast.parse(textwrap.dedent("".join(lines)))
        node = tree.body[0]
        assert isinstance(node, ast.FunctionDef)
        self._specialise(node, fn.__globals__)
        cname = self._cname(fn, name)
        doc = ast.get_docstring(node) or ""
        where = (inspect.getsourcefile(fn) or "?", first)
        f = _Fn(name, cname, node, fn.__globals__, [a.arg for a in node.args.args], doc=doc)
        f.where = where
        f.short = fn.__name__
        self.fns[name] = f
        self.order.append(name)
        for sub in ast.walk(node):
            if isinstance(sub, ast.Call) and isinstance(sub.func, ast.Name):
                target = f.glb.get(sub.func.id)
                if _py_func(target) is not None:
                    self._load(target)

    def _known(self, test: ast.expr, glb: dict[str, Any]) -> bool | None:
        """The value of ``pred(t) == k`` or ``pred(t) != k`` for a table predicate ``pred``
        (a core function marked :func:`table_predicate`) of a constant table t, else None."""
        if not (
            isinstance(test, ast.Compare)
            and len(test.ops) == 1
            and isinstance(test.ops[0], (ast.Eq, ast.NotEq))
            and isinstance(test.left, ast.Call)
            and isinstance(test.left.func, ast.Name)
            and len(test.left.args) == 1
            and isinstance(test.left.args[0], ast.Name)
            and test.left.args[0].id in self.tables
            and isinstance(test.comparators[0], ast.Constant)
        ):
            return None
        py = _py_func(glb.get(test.left.func.id))
        if py is None or not getattr(py, "_table_predicate", False):
            return None
        value = int(py(self.tables[test.left.args[0].id])) == test.comparators[0].value
        return value if isinstance(test.ops[0], ast.Eq) else not value

    def _passed_through(self, g: _Fn, prm: str) -> bool:
        """Whether ``g`` uses its parameter ``prm`` only as an argument of core functions (or
        not at all, where a table predicate left its use out)."""
        passed = {
            id(a)
            for sub in ast.walk(g.node)
            if isinstance(sub, ast.Call) and self.callee(g, sub) is not None
            for a in sub.args
            if isinstance(a, ast.Name) and a.id == prm
        }
        return all(
            id(n) in passed
            for st in g.node.body
            for n in ast.walk(st)
            if isinstance(n, ast.Name) and n.id == prm
        )

    def _specialise(self, node: ast.FunctionDef, glb: dict[str, Any]) -> None:
        """Keep only the branch a table predicate takes on this program's tables, so that a
        head's generated code holds no function its tables never reach."""

        def prune(stmts: list[ast.stmt]) -> list[ast.stmt]:
            out: list[ast.stmt] = []
            for st in stmts:
                if isinstance(st, ast.If):
                    known = self._known(st.test, glb)
                    if known is not None:
                        kept = prune(st.body if known else st.orelse)
                        out += kept
                        if kept and isinstance(kept[-1], ast.Return):
                            return out  # what follows is never reached
                        continue
                    st.body, st.orelse = prune(st.body), prune(st.orelse)
                elif isinstance(st, ast.For):
                    st.body = prune(st.body)
                out.append(st)
            return out

        node.body = prune(node.body)

    def callee(self, f: _Fn, call: ast.Call) -> _Fn | None:
        if isinstance(call.func, ast.Name):
            target = f.glb.get(call.func.id)
            py = _py_func(target)
            if py is not None:
                return self.fns[self._key(py)]
        return None

    # -- typing ------------------------------------------------------------------------------

    def _infer_kinds(self) -> None:
        for f in self.fns.values():
            for prm in f.params:
                if prm in TABLES:
                    f.kinds[prm] = "table"
                elif prm == STRUCT_PARAM:
                    f.kinds[prm] = "struct"
                elif prm in INT_ARRAYS:
                    f.kinds[prm] = "iarray"
                elif prm in INT_PARAMS:
                    f.kinds[prm] = "int"
                else:
                    f.kinds[prm] = "double"
            for sub in ast.walk(f.node):
                if isinstance(sub, ast.Subscript) and isinstance(sub.value, ast.Name):
                    if f.kinds.get(sub.value.id) == "double":
                        f.kinds[sub.value.id] = "array"
        changed = True
        while changed:
            changed = False
            for f in self.fns.values():
                for sub in ast.walk(f.node):
                    if not isinstance(sub, ast.Call):
                        continue
                    g = self.callee(f, sub)
                    if g is None:
                        continue
                    for prm, arg in zip(g.params, sub.args, strict=False):
                        if g.kinds[prm] == "array" and isinstance(arg, ast.Name):
                            if f.kinds.get(arg.id) == "double":
                                f.kinds[arg.id] = "array"
                                changed = True
                        # A parameter the (specialised) callee never reads takes the kind of
                        # what it is given: an array stays one.
                        elif (
                            g.kinds[prm] == "double"
                            and isinstance(arg, ast.Name)
                            and self._passed_through(g, prm)
                            and (f.kinds.get(arg.id) == "array" or arg.id in _empty_locals(f.node))
                        ):
                            g.kinds[prm] = "array"
                            changed = True

    def const(self, f: _Fn, node: ast.expr) -> Any:
        """The value of a constant expression (module constants, literals, + − × //)."""
        if isinstance(node, ast.Constant) and isinstance(node.value, int | float):
            return node.value
        if isinstance(node, ast.Name) and node.id in f.glb and node.id not in f.kinds:
            value = f.glb[node.id]
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise f.fail(node, f"{node.id} is not a numeric constant")
            return value
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub):
            return -self.const(f, node.operand)
        if isinstance(node, ast.BinOp):
            a, b = self.const(f, node.left), self.const(f, node.right)
            ops = {ast.Add: a + b, ast.Sub: a - b, ast.Mult: a * b}
            if type(node.op) in ops:
                return ops[type(node.op)]
        raise f.fail(node, "is not a constant expression")

    def _is_const(self, f: _Fn, node: ast.expr) -> bool:
        try:
            self.const(f, node)
        except CoreSubsetError:
            return False
        return True

    def type_of(self, f: _Fn, node: ast.expr) -> str:
        if isinstance(node, ast.Constant):
            if isinstance(node.value, bool):
                raise f.fail(node, "booleans are not in the core subset; use 0 and 1")
            if isinstance(node.value, int):
                return "int"
            if isinstance(node.value, float):
                return "double"
            raise f.fail(node, f"constant {node.value!r} is not a number")
        if isinstance(node, ast.Name):
            if node.id in f.local_arrays or f.kinds.get(node.id) in ("array", "iarray", "table"):
                return "array"
            if node.id in f.local_types:
                return f.local_types[node.id]
            if node.id in f.kinds:
                return "int" if f.kinds[node.id] == "int" else "double"
            value = self.const(f, node)
            return "int" if isinstance(value, int) else "double"
        if isinstance(node, ast.Attribute):
            return "double"
        if isinstance(node, ast.BinOp):
            a, b = self.type_of(f, node.left), self.type_of(f, node.right)
            if isinstance(node.op, ast.Div):
                return "double"
            return "int" if a == b == "int" else "double"
        if isinstance(node, ast.UnaryOp):
            return "bool" if isinstance(node.op, ast.Not) else self.type_of(f, node.operand)
        if isinstance(node, ast.Compare | ast.BoolOp):
            return "bool"
        if isinstance(node, ast.IfExp):
            a, b = self.type_of(f, node.body), self.type_of(f, node.orelse)
            return "int" if a == b == "int" else "double"
        if isinstance(node, ast.Subscript):
            if not isinstance(node.value, ast.Name):
                raise f.fail(node, "index a named array")
            return "int" if f.kinds.get(node.value.id) == "iarray" else "double"
        if isinstance(node, ast.Call):
            g = self.callee(f, node)
            if g is not None:
                return g.ret
            if isinstance(node.func, ast.Name) and node.func.id == "int":
                return "int"
            if isinstance(node.func, ast.Name) and node.func.id == "abs":
                return self.type_of(f, node.args[0])
            if isinstance(node.func, ast.Attribute) and node.func.attr == "isfinite":
                return "bool"
            return "double"
        raise f.fail(node, f"{type(node).__name__} is not in the core subset")

    def _type_function(self, f: _Fn) -> None:
        self._infer_locals(f)
        self._infer_return(f, set())

    def _infer_locals(self, f: _Fn) -> None:
        def visit(stmts: list[ast.stmt]) -> None:
            for st in stmts:
                if isinstance(st, ast.Assign):
                    if len(st.targets) != 1 or not isinstance(
                        st.targets[0], ast.Name | ast.Subscript
                    ):
                        raise f.fail(st, "assign one name or one element at a time")
                    tgt = st.targets[0]
                    if isinstance(tgt, ast.Name) and tgt.id not in f.kinds:
                        v = st.value
                        if (
                            isinstance(v, ast.Call)
                            and isinstance(v.func, ast.Attribute)
                            and v.func.attr == "empty"
                        ):
                            f.local_arrays[tgt.id] = int(self.const(f, v.args[0]))
                        elif tgt.id not in f.local_types:
                            kind = self.type_of(f, v)
                            if kind == "bool":
                                raise f.fail(
                                    st, f"{tgt.id}: boolean variables are not in the subset"
                                )
                            f.local_types[tgt.id] = kind
                elif isinstance(st, ast.AugAssign):
                    if isinstance(st.target, ast.Name) and st.target.id not in f.local_types:
                        raise f.fail(st, f"{st.target.id} is updated before it is assigned")
                elif isinstance(st, ast.AnnAssign):
                    assert isinstance(st.target, ast.Name)
                    ann = st.annotation
                    f.local_types[st.target.id] = (
                        "int" if isinstance(ann, ast.Name) and ann.id == "int" else "double"
                    )
                elif isinstance(st, ast.If):
                    visit(st.body)
                    visit(st.orelse)
                elif isinstance(st, ast.For):
                    if not isinstance(st.target, ast.Name):
                        raise f.fail(st, "loop over one name")
                    f.local_types[st.target.id] = "int"
                    if st.orelse:
                        raise f.fail(st, "for ... else is not in the subset")
                    visit(st.body)

        visit(f.node.body)

    def _infer_return(self, f: _Fn, seen: set[str]) -> str:
        if f.name in seen:
            return f.ret
        seen.add(f.name)
        for sub in ast.walk(f.node):
            if isinstance(sub, ast.Return):
                if sub.value is None:
                    raise f.fail(sub, "return a value (an int status)")
                f.ret = self.type_of(f, sub.value)
                if f.ret == "bool":
                    raise f.fail(sub, "return 0 or 1, not a boolean")
                return f.ret
        raise f.fail(f.node, "a core function returns a value")

    def calls(self, f: _Fn) -> Iterator[tuple[ast.Call, _Fn]]:
        """Each call in ``f`` to a core function, with that function."""
        for sub in ast.walk(f.node):
            if isinstance(sub, ast.Call) and (g := self.callee(f, sub)) is not None:
                yield sub, g

    def callees_first(self) -> list[str]:
        """Every function after the functions it calls (Structured Text declares before use)."""
        out: list[str] = []
        seen: set[str] = set()

        def visit(name: str) -> None:
            if name in seen:
                return
            seen.add(name)
            for _, g in self.calls(self.fns[name]):
                visit(g.name)
            out.append(name)

        for name in self.order:
            visit(name)
        return out

    def _check_array_arguments(self) -> None:
        """An array parameter gets a named array (C passes a pointer, ST a variable)."""
        for f in self.fns.values():
            for call, g in self.calls(f):
                for prm, arg in zip(g.params, call.args, strict=False):
                    if g.kinds[prm] in ("array", "iarray") and not isinstance(arg, ast.Name):
                        raise f.fail(call, f"pass a named array to {g.short}({prm})")

    def array_sizes(
        self, public: dict[str, dict[str, int]]
    ) -> tuple[dict[tuple[str, str], int], dict[tuple[str, str], int]]:
        """The length of every array parameter and local array, keyed (function, name), and
        the lengths ``public`` gives the roots' array parameters.

        An array passed to a parameter shares its type: the arrays joined by calls form one
        class, as long as its longest member (a local array, or a root's parameter). A root's
        parameter shorter than its class is copied in and out of a local of the class's length
        (the callees read and write only its first elements, as they do in Python). Structured
        Text of edition 2 needs the lengths: it has no ``ARRAY[*]``.
        """
        parent: dict[tuple[str, str], tuple[str, str]] = {}

        def find(key: tuple[str, str]) -> tuple[str, str]:
            while parent.setdefault(key, key) != key:
                key = parent[key]
            return key

        known: dict[tuple[str, str], int] = {}
        pinned: dict[tuple[str, str], int] = {}
        for f in self.fns.values():
            for name, size in f.local_arrays.items():
                known[(f.name, name)] = size
            for prm in f.params:
                if f.kinds[prm] == "array":
                    find((f.name, prm))
            for prm, size in public.get(f.cname, {}).items() if f.name in self.roots else ():
                if f.kinds.get(prm) == "array":
                    known[(f.name, prm)] = pinned[(f.name, prm)] = size
            for call, g in self.calls(f):
                for prm, arg in zip(g.params, call.args, strict=False):
                    if g.kinds[prm] == "array":
                        if not isinstance(arg, ast.Name):
                            raise f.fail(call, f"pass a named array to {g.name}({prm})")
                        a, b = find((f.name, arg.id)), find((g.name, prm))
                        if a != b:
                            parent[a] = b
        longest: dict[tuple[str, str], int] = {}
        for key, size in known.items():
            root = find(key)
            longest[root] = max(longest.get(root, 0), size)
        sizes: dict[tuple[str, str], int] = {}
        for key in list(parent):
            root = find(key)
            if root not in longest:
                f = self.fns[key[0]]
                raise f.fail(f.node, f"the length of array {key[1]} is not known")
            sizes[key] = longest[root]
        return sizes, pinned

    def _infer_written(self) -> None:
        for f in self.fns.values():
            for sub in ast.walk(f.node):
                if isinstance(sub, ast.Assign | ast.AugAssign):
                    tgts = sub.targets if isinstance(sub, ast.Assign) else [sub.target]
                    for t in tgts:
                        if isinstance(t, ast.Subscript) and isinstance(t.value, ast.Name):
                            f.written.add(t.value.id)
        changed = True
        while changed:
            changed = False
            for f in self.fns.values():
                for sub in ast.walk(f.node):
                    if isinstance(sub, ast.Call) and (g := self.callee(f, sub)) is not None:
                        for prm, arg in zip(g.params, sub.args, strict=False):
                            if isinstance(arg, ast.Name) and prm in g.written:
                                if arg.id not in f.written:
                                    f.written.add(arg.id)
                                    changed = True


# -- printing --------------------------------------------------------------------------------


def _c_float(x: float) -> str:
    if math.isnan(x):
        return "NAN"
    if math.isinf(x):
        return "INFINITY" if x > 0 else "(-INFINITY)"
    text = repr(float(x))
    return text if any(ch in text for ch in ".en") else text + ".0"


def _st_float(x: float) -> str:
    if math.isnan(x):
        return "(-" + ST_BIG + ")"
    if math.isinf(x):
        return ST_BIG if x > 0 else "(-" + ST_BIG + ")"
    text = repr(float(x))
    if "e" in text:
        mant, exp = text.split("e")
        if "." not in mant:
            mant += ".0"
        return f"{mant}E{exp}"
    return text if "." in text else text + ".0"


def _st_literal(x: float) -> str:
    """A constant for an initialiser: the same number as :func:`_st_float`, never bracketed."""
    text = _st_float(x)
    return text[1:-1] if text.startswith("(") else text


def _comment(text: str) -> str:
    """Docstring text for a C or ST comment: no reST markup, no comment terminators."""
    for markup in (":func:", ":mod:", ":class:", ":data:", "``"):
        text = text.replace(markup, "")
    return text.replace("`", "").replace("*/", "* /").replace("*)", "* )").replace("(*", "( *")


class _Printer:
    """Shared walk of a function body; C and ST differ in the leaves."""

    lang = ""

    def __init__(self, prog: CoreProgram, f: _Fn) -> None:
        self.prog, self.f = prog, f
        self.discard: set[str] = set()

    # names
    def var(self, name: str) -> str:
        return "ph_it" if name == "_" else name

    def num(self, value: float | int, kind: str) -> str:
        if isinstance(value, int) and kind == "int":
            return str(value)
        return self.float_lit(float(value))

    def float_lit(self, x: float) -> str:
        raise NotImplementedError

    def expr(self, node: ast.expr, want: str = "") -> str:
        f = self.f
        kind = (
            self.prog.type_of(f, node)
            if not isinstance(node, ast.Name) or node.id != "_"
            else "int"
        )
        text = self._expr(node)
        if want == "double" and kind == "int":
            return self.to_double(text)
        return text

    def to_double(self, text: str) -> str:
        raise NotImplementedError

    def _expr(self, node: ast.expr) -> str:
        f, prog = self.f, self.prog
        if isinstance(node, ast.Constant):
            kind = prog.type_of(f, node)  # refuses anything but int and float
            assert isinstance(node.value, int | float)
            return self.num(node.value, kind)
        if isinstance(node, ast.Name):
            if node.id in f.kinds or node.id in f.local_types or node.id in f.local_arrays:
                return self.var(node.id)
            value = prog.const(f, node)
            return self.num(value, "int" if isinstance(value, int) else "double")
        if isinstance(node, ast.Attribute):
            if isinstance(node.value, ast.Name) and node.value.id == "math":
                consts = {"inf": math.inf, "nan": math.nan, "pi": math.pi}
                if node.attr in consts:
                    return self.float_lit(consts[node.attr])
            raise f.fail(node, f"attribute {ast.unparse(node)} is not in the core subset")
        if isinstance(node, ast.BinOp):
            ops = {ast.Add: "+", ast.Sub: "-", ast.Mult: "*", ast.Div: "/"}
            if type(node.op) not in ops:
                raise f.fail(node, f"operator {type(node.op).__name__} is not in the core subset")
            both_int = prog.type_of(f, node) == "int"
            want = "" if both_int else "double"
            return (
                f"({self.expr(node.left, want)} {ops[type(node.op)]} {self.expr(node.right, want)})"
            )
        if isinstance(node, ast.UnaryOp):
            if isinstance(node.op, ast.USub):
                return f"(-{self._expr(node.operand)})"
            if isinstance(node.op, ast.Not):
                return self.not_(self._expr(node.operand))
            raise f.fail(node, "unary operator not in the core subset")
        if isinstance(node, ast.Compare):
            if len(node.ops) != 1:
                raise f.fail(node, "chain comparisons with 'and'")
            a, b = node.left, node.comparators[0]
            mixed = {prog.type_of(f, a), prog.type_of(f, b)} == {"int", "double"}
            want = "double" if mixed else ""
            return f"({self.expr(a, want)} {self.cmp(node.ops[0])} {self.expr(b, want)})"
        if isinstance(node, ast.BoolOp):
            op = self.and_ if isinstance(node.op, ast.And) else self.or_
            return "(" + f" {op} ".join(self._expr(v) for v in node.values) + ")"
        if isinstance(node, ast.IfExp):
            kind = prog.type_of(f, node)
            want = "" if kind == "int" else "double"
            return self.ifexp(
                self._expr(node.test), self.expr(node.body, want), self.expr(node.orelse, want)
            )
        if isinstance(node, ast.Subscript):
            return self.subscript(node)
        if isinstance(node, ast.Call):
            return self.call(node)
        raise f.fail(node, f"{type(node).__name__} is not in the core subset")

    def subscript(self, node: ast.Subscript) -> str:
        f, prog = self.f, self.prog
        if not isinstance(node.value, ast.Name):
            raise f.fail(node, "index a named array")
        name = node.value.id
        kind = f.kinds.get(name, "array" if name in f.local_arrays else "")
        if kind == "struct":
            idx = int(prog.const(f, node.slice))
            return self.field(name, idx)
        if kind == "table":
            if prog._is_const(f, node.slice):
                idx = int(prog.const(f, node.slice))
                return self.table_elem(name, str(idx))
            return self.table_elem(name, self.expr(node.slice))
        if kind in ("array", "iarray"):
            return self.elem(name, kind, self.expr(node.slice))
        raise f.fail(node, f"{name} is not an array")

    def call(self, node: ast.Call) -> str:
        f, prog = self.f, self.prog
        g = prog.callee(f, node)
        if g is not None:
            pairs = []
            for prm, arg in zip(g.params, node.args, strict=True):
                if g.kinds[prm] == "table":
                    continue
                want = "double" if g.kinds[prm] == "double" else ""
                pairs.append((prm, self.expr(arg, want)))
            return self.core_call(g, pairs)
        if isinstance(node.func, ast.Attribute) and isinstance(node.func.value, ast.Name):
            if node.func.value.id == "math" and node.func.attr in _MATH_C:
                return self.math(node.func.attr, [self.expr(a, "double") for a in node.args])
            if node.func.value.id == "math" and node.func.attr == "isfinite":
                return self.isfinite(self.expr(node.args[0], "double"))
        if isinstance(node.func, ast.Name) and node.func.id == "abs":
            return self.abs_(self.expr(node.args[0]))
        if isinstance(node.func, ast.Name) and node.func.id == "int":
            return self.to_int(self.expr(node.args[0], "double"))
        raise f.fail(node, f"call {ast.unparse(node.func)} is not in the core subset")

    # statements
    def stmts(self, body: list[ast.stmt], ind: str) -> list[str]:
        out: list[str] = []
        for st in body:
            out += self.stmt(st, ind)
        return out

    def target_kind(self, tgt: ast.expr) -> str:
        f = self.f
        if isinstance(tgt, ast.Name):
            return f.local_types.get(tgt.id, "double")
        if isinstance(tgt, ast.Subscript) and isinstance(tgt.value, ast.Name):
            return "int" if f.kinds.get(tgt.value.id) == "iarray" else "double"
        raise f.fail(tgt, "assign a name or an element")

    def stmt(self, st: ast.stmt, ind: str) -> list[str]:
        f = self.f
        if isinstance(st, ast.Expr):
            if isinstance(st.value, ast.Constant) and isinstance(st.value.value, str):
                return []
            if isinstance(st.value, ast.Call) and (g := self.prog.callee(f, st.value)) is not None:
                return [ind + self.call_stmt(g, self._expr(st.value))]
            raise f.fail(st, "an expression statement must call a core function")
        if isinstance(st, ast.Assign | ast.AnnAssign):
            tgt = st.targets[0] if isinstance(st, ast.Assign) else st.target
            if isinstance(tgt, ast.Name) and tgt.id in f.local_arrays:
                return []
            assert st.value is not None
            kind = self.target_kind(tgt)
            want = "double" if kind == "double" else ""
            return [ind + self.assign(self.lvalue(tgt), self.expr(st.value, want))]
        if isinstance(st, ast.AugAssign):
            ops = {ast.Add: "+", ast.Sub: "-", ast.Mult: "*"}
            if type(st.op) not in ops:
                raise f.fail(st, "augmented operator not in the core subset")
            lv = self.lvalue(st.target)
            kind = self.target_kind(st.target)
            want = "double" if kind == "double" else ""
            return [ind + self.assign(lv, f"({lv} {ops[type(st.op)]} {self.expr(st.value, want)})")]
        if isinstance(st, ast.If):
            return self.if_(st, ind)
        if isinstance(st, ast.For):
            return self.for_(st, ind)
        if isinstance(st, ast.Break):
            return [ind + self.break_()]
        if isinstance(st, ast.Pass):
            return []
        if isinstance(st, ast.Return):
            assert st.value is not None
            return self.return_(self.expr(st.value, "double" if f.ret == "double" else ""), ind)
        raise f.fail(st, f"{type(st).__name__} is not in the core subset")

    def lvalue(self, tgt: ast.expr) -> str:
        if isinstance(tgt, ast.Name):
            return self.var(tgt.id)
        if isinstance(tgt, ast.Subscript):
            return self.subscript(tgt)
        raise self.f.fail(tgt, "assign a name or an element")

    def range_bounds(self, st: ast.For) -> tuple[str, str]:
        it = st.iter
        f = self.f
        if not (
            isinstance(it, ast.Call)
            and isinstance(it.func, ast.Name)
            and it.func.id == "range"
            and 1 <= len(it.args) <= 2
        ):
            raise f.fail(st, "loop over range(n) or range(a, b)")
        lo = self.expr(it.args[0]) if len(it.args) == 2 else "0"
        hi_node = it.args[-1]
        return lo, self.expr(hi_node)

    # language hooks
    and_ = "&&"
    or_ = "||"

    def not_(self, text: str) -> str:
        raise NotImplementedError

    def cmp(self, op: ast.cmpop) -> str:
        raise NotImplementedError

    def ifexp(self, test: str, body: str, orelse: str) -> str:
        raise NotImplementedError

    def field(self, name: str, idx: int) -> str:
        raise NotImplementedError

    def table_elem(self, name: str, idx: str) -> str:
        raise NotImplementedError

    def elem(self, name: str, kind: str, idx: str) -> str:
        raise NotImplementedError

    def core_call(self, g: _Fn, pairs: list[tuple[str, str]]) -> str:
        raise NotImplementedError

    def call_stmt(self, g: _Fn, text: str) -> str:
        raise NotImplementedError

    def math(self, name: str, args: list[str]) -> str:
        raise NotImplementedError

    def isfinite(self, text: str) -> str:
        raise NotImplementedError

    def abs_(self, text: str) -> str:
        raise NotImplementedError

    def to_int(self, text: str) -> str:
        raise NotImplementedError

    def assign(self, lv: str, value: str) -> str:
        raise NotImplementedError

    #: Block syntax of the language: the lines that open, continue and close an ``if``
    #: ({c}: the condition) and a ``for`` ({v}: the variable, from {lo} to {hi} − 1).
    if_head = elif_head = else_head = end_if = for_head = end_for = ""

    def if_(self, st: ast.If, ind: str) -> list[str]:
        out = [ind + self.if_head.format(c=self._expr(st.test))]
        out += self.stmts(st.body, ind + "    ")
        orelse = st.orelse
        while len(orelse) == 1 and isinstance(orelse[0], ast.If):  # elif chains
            nxt = orelse[0]
            out.append(ind + self.elif_head.format(c=self._expr(nxt.test)))
            out += self.stmts(nxt.body, ind + "    ")
            orelse = nxt.orelse
        if orelse:
            out.append(ind + self.else_head.format())
            out += self.stmts(orelse, ind + "    ")
        out.append(ind + self.end_if.format())
        return out

    def for_(self, st: ast.For, ind: str) -> list[str]:
        assert isinstance(st.target, ast.Name)
        lo, hi = self.range_bounds(st)
        out = [ind + self.for_head.format(v=self.var(st.target.id), lo=lo, hi=hi)]
        out += self.stmts(st.body, ind + "    ")
        out.append(ind + self.end_for.format())
        return out

    def break_(self) -> str:
        raise NotImplementedError

    def return_(self, value: str, ind: str) -> list[str]:
        raise NotImplementedError


def _struct_fields() -> tuple[str, ...]:
    from powerhead.limits.guard.guard_kernel import STATE_FIELDS

    return STATE_FIELDS


class _CPrinter(_Printer):
    lang = "c"

    def float_lit(self, x: float) -> str:
        return _c_float(x)

    def to_double(self, text: str) -> str:
        return f"(double){text}"

    def not_(self, text: str) -> str:
        return f"(!{text})"

    def cmp(self, op: ast.cmpop) -> str:
        return {
            ast.Lt: "<",
            ast.LtE: "<=",
            ast.Gt: ">",
            ast.GtE: ">=",
            ast.Eq: "==",
            ast.NotEq: "!=",
        }[type(op)]

    def ifexp(self, test: str, body: str, orelse: str) -> str:
        return f"({test} ? {body} : {orelse})"

    def field(self, name: str, idx: int) -> str:
        return f"{name}->{_struct_fields()[idx]}"

    def table_elem(self, name: str, idx: str) -> str:
        return f"ph_{name}[{idx}]"

    def elem(self, name: str, kind: str, idx: str) -> str:
        return f"{name}[{idx}]"

    def core_call(self, g: _Fn, pairs: list[tuple[str, str]]) -> str:
        return f"{g.cname}({', '.join(v for _, v in pairs)})"

    def call_stmt(self, g: _Fn, text: str) -> str:
        return f"(void){text};"

    def math(self, name: str, args: list[str]) -> str:
        return f"{_MATH_C[name]}({', '.join(args)})"

    def isfinite(self, text: str) -> str:
        return f"isfinite({text})"

    def abs_(self, text: str) -> str:
        return f"ph_fabs({text})"

    def to_int(self, text: str) -> str:
        return f"(int)({text})"

    def assign(self, lv: str, value: str) -> str:
        return f"{lv} = {value};"

    if_head = "if ({c}) {{"
    elif_head = "}} else if ({c}) {{"
    else_head = "}} else {{"
    end_if = "}}"
    for_head = "for ({v} = {lo}; {v} < {hi}; ++{v}) {{"
    end_for = "}}"

    def break_(self) -> str:
        return "break;"

    def return_(self, value: str, ind: str) -> list[str]:
        return [f"{ind}return {value};"]

    def signature(self, public_sizes: dict[str, int] | None = None) -> str:
        f = self.f
        parts = []
        for prm in f.params:
            kind = f.kinds[prm]
            if kind == "table":
                continue
            const = "" if prm in f.written else "const "
            if kind == "double":
                parts.append(f"double {prm}")
            elif kind == "int":
                parts.append(f"int {prm}")
            elif kind == "struct":
                parts.append(f"{const}{STRUCT_TYPE} *{prm}")
            elif kind == "iarray":
                parts.append(f"int *{prm}")
            else:
                size = (public_sizes or {}).get(prm)
                parts.append(f"{const}double {prm}[{size}]" if size else f"{const}double *{prm}")
        ret = "int" if f.ret == "int" else "double"
        return f"{ret} {f.cname}({', '.join(parts) or 'void'})"

    def body(self) -> list[str]:
        f = self.f
        lines = []
        doubles = [self.var(n) for n, k in f.local_types.items() if k == "double"]
        ints = [self.var(n) for n, k in f.local_types.items() if k == "int"]
        if doubles:
            lines.append("    double " + ", ".join(f"{n} = 0.0" for n in doubles) + ";")
        if ints:
            lines.append("    int " + ", ".join(f"{n} = 0" for n in ints) + ";")
        for n, size in f.local_arrays.items():
            lines.append(f"    double {n}[{size}];")
        read = _names_read(f.node)
        for n in f.params:
            if n not in read and f.kinds[n] not in ("table", "struct"):
                # A branch the head's tables never take was left out (a table predicate).
                lines.append(f"    (void){self.var(n)};")
        lines += self.stmts(f.node.body, "    ")
        return lines


@dataclass(frozen=True)
class STNames:
    """The names of one Structured Text export, so that several sit in one PLC project.

    Attributes:
        ns: the export's namespace, in every internal name (``ph_<ns>_...``), its array types
            (``ph_<ns>_vec<N>``) and its table readers (``ph_<ns>_table_<name>``).
        rename_roots: whether the public functions ``powerhead_<x>`` become
            ``powerhead_<ns>_<x>`` (the single-check exports) or keep their names (the core).
    """

    ns: str
    rename_roots: bool = True

    def root(self, cname: str) -> str:
        """The ST name of the public function whose C name is ``cname``."""
        rest = cname.removeprefix("powerhead_")
        return f"powerhead_{self.ns}_{rest}" if self.rename_roots else cname

    def function(self, prog: CoreProgram, f: _Fn) -> str:
        if f.name in prog.roots:
            return self.root(f.cname)
        rest = f.cname.removeprefix("ph_")
        return f"ph_{rest}" if rest.startswith(f"{self.ns}_") else f"ph_{self.ns}_{rest}"

    def vec(self, size: int) -> str:
        return f"ph_{self.ns}_vec{size}"

    def table(self, name: str) -> str:
        return f"ph_{self.ns}_table_{name}"

    @property
    def atan2(self) -> str:
        return f"ph_{self.ns}_atan2"


#: Values per row of a table reader's constant rows, and per line of text.
ST_TABLE_ROW = 16
ST_VALUES_PER_LINE = 4


class _STPrinter(_Printer):
    lang = "st"
    and_ = "AND"
    or_ = "OR"

    def __init__(
        self,
        prog: CoreProgram,
        f: _Fn,
        names: STNames | None = None,
        sizes: dict[tuple[str, str], int] | None = None,
        pinned: dict[tuple[str, str], int] | None = None,
    ) -> None:
        super().__init__(prog, f)
        self.names = names or STNames("core", rename_roots=False)
        self.sizes = sizes or {}
        #: A root's array parameter shorter than its class: (its length) for copying.
        self.copies = {
            prm: n
            for (fn, prm), n in (pinned or {}).items()
            if fn == f.name and n != self.sizes.get((fn, prm))
        }

    def var(self, name: str) -> str:
        name = "ph_it" if name == "_" else name
        if name in getattr(self, "copies", {}):
            return name + "_w"
        return name + "_v" if name.lower() in _ST_RESERVED else name

    def param(self, name: str) -> str:
        """A parameter's own name (a copied array's working local is :meth:`var`)."""
        return name + "_v" if name.lower() in _ST_RESERVED else name

    def copy(self, prm: str, inward: bool, ind: str) -> list[str]:
        n = self.copies[prm]
        own, work = self.param(prm), self.var(prm)
        dst, src = (work, own) if inward else (own, work)
        return [
            f"{ind}FOR ph_k := 0 TO {n - 1} DO",
            f"{ind}    {dst}[ph_k] := {src}[ph_k];",
            f"{ind}END_FOR;",
        ]

    def float_lit(self, x: float) -> str:
        return _st_float(x)

    def to_double(self, text: str) -> str:
        return f"DINT_TO_LREAL({text})"

    def not_(self, text: str) -> str:
        return f"(NOT {text})"

    def cmp(self, op: ast.cmpop) -> str:
        return {
            ast.Lt: "<",
            ast.LtE: "<=",
            ast.Gt: ">",
            ast.GtE: ">=",
            ast.Eq: "=",
            ast.NotEq: "<>",
        }[type(op)]

    def ifexp(self, test: str, body: str, orelse: str) -> str:
        return f"SEL({test}, {orelse}, {body})"

    def field(self, name: str, idx: int) -> str:
        return f"{self.var(name)}.{_struct_fields()[idx]}"

    def table_elem(self, name: str, idx: str) -> str:
        return f"{self.names.table(name)}({idx})"

    def elem(self, name: str, kind: str, idx: str) -> str:
        return self.var(name) if kind == "iarray" else f"{self.var(name)}[{idx}]"

    def core_call(self, g: _Fn, pairs: list[tuple[str, str]]) -> str:
        name = self.names.function(self.prog, g)
        return f"{name}({', '.join(f'{self.var(k)} := {v}' for k, v in pairs)})"

    def call_stmt(self, g: _Fn, text: str) -> str:
        name = "ph_ret_i" if g.ret == "int" else "ph_ret_d"
        self.discard.add(name)
        return f"{name} := {text};"

    def math(self, name: str, args: list[str]) -> str:
        func = self.names.atan2 if name == "atan2" else _MATH_ST[name]
        return f"{func}({', '.join(args)})"

    def isfinite(self, text: str) -> str:
        return f"(ABS({text}) < {ST_BIG})"

    def abs_(self, text: str) -> str:
        return f"ABS({text})"

    def to_int(self, text: str) -> str:
        return f"TRUNC({text})"

    def assign(self, lv: str, value: str) -> str:
        return f"{lv} := {value};"

    if_head = "IF {c} THEN"
    elif_head = "ELSIF {c} THEN"
    else_head = "ELSE"
    end_if = "END_IF;"
    for_head = "FOR {v} := {lo} TO {hi} - 1 DO"
    end_for = "END_FOR;"

    def break_(self) -> str:
        return "EXIT;"

    def return_(self, value: str, ind: str) -> list[str]:
        name = self.names.function(self.prog, self.f)
        if not self.copies:
            return [f"{ind}{name} := {value};", f"{ind}RETURN;"]
        ret = "ph_ret_i" if self.f.ret == "int" else "ph_ret_d"
        self.discard.add(ret)
        out = [f"{ind}{ret} := {value};"]
        for prm in self.copies:
            out += self.copy(prm, False, ind)
        return [*out, f"{ind}{name} := {ret};", f"{ind}RETURN;"]

    def array_type(self, name: str) -> str:
        size = self.sizes.get((self.f.name, name))
        return self.names.vec(size) if size else "ARRAY[*] OF LREAL"

    def function(self) -> list[str]:
        f = self.f
        body = [line for prm in self.copies for line in self.copy(prm, True, "    ")]
        body += self.stmts(f.node.body, "    ")
        ret = "DINT" if f.ret == "int" else "LREAL"
        name = self.names.function(self.prog, f)
        lines = [
            f"(* {_comment(_first_paragraph(f.doc) or f.short)} *)",
            f"FUNCTION {name} : {ret}",
        ]
        ins = [p for p in f.params if f.kinds[p] in ("double", "int")]
        refs = [p for p in f.params if f.kinds[p] in ("array", "iarray", "struct")]
        if ins:
            lines.append("VAR_INPUT")
            for prm in ins:
                lines.append(
                    f"    {self.var(prm)} : {'DINT' if f.kinds[prm] == 'int' else 'LREAL'};"
                )
            lines.append("END_VAR")
        if refs:
            lines.append("VAR_IN_OUT")
            for prm in refs:
                kind = f.kinds[prm]
                typ = {"iarray": "DINT", "struct": STRUCT_TYPE}.get(kind) or self.array_type(prm)
                if prm in self.copies:
                    typ = self.names.vec(self.copies[prm])
                lines.append(f"    {self.param(prm)} : {typ};")
            lines.append("END_VAR")
        local_d = [self.var(n) for n, k in f.local_types.items() if k == "double"]
        local_i = [self.var(n) for n, k in f.local_types.items() if k == "int"]
        local_i += sorted(n for n in self.discard if n.endswith("_i"))
        local_d += sorted(n for n in self.discard if n.endswith("_d"))
        local_i += ["ph_k"] if self.copies else []
        if local_d or local_i or f.local_arrays or self.copies:
            lines.append("VAR")
            if local_d:
                lines.append(f"    {', '.join(local_d)} : LREAL;")
            if local_i:
                lines.append(f"    {', '.join(local_i)} : DINT;")
            for n in f.local_arrays:
                lines.append(f"    {self.var(n)} : {self.array_type(n)};")
            for prm in self.copies:
                lines.append(f"    {self.var(prm)} : {self.array_type(prm)};")
            lines.append("END_VAR")
        lines += body
        lines.append("END_FUNCTION")
        return lines


def _first_paragraph(doc: str) -> str:
    """A docstring's first paragraph on one line: a whole sentence for a comment."""
    para = doc.strip().split("\n\n", 1)[0]
    return " ".join(para.split())


def _st_table_reader(names: STNames, table: str, values: np.ndarray) -> list[str]:
    """One function returning element i of a constant table (−1.0E308 outside 0..N−1).

    The values sit in rows of :data:`ST_TABLE_ROW` constants: an initialiser of a few values
    is read fast by every parser (the Earley parser of blark takes time cubic in a list's
    length), and the table appears once however many functions read it.
    """
    func = names.table(table)
    n = len(values)
    lines = [
        f"(* Element i (0..{n - 1}) of the constant table {table}: {n} values in rows of "
        f"{ST_TABLE_ROW}; -{ST_BIG} outside. *)",
        f"FUNCTION {func} : LREAL",
        "VAR_INPUT",
        "    i : DINT;",
        "END_VAR",
        "VAR CONSTANT",
    ]
    rows = range(0, n, ST_TABLE_ROW)
    for r, start in enumerate(rows):
        row = [_st_literal(float(v)) for v in values[start : start + ST_TABLE_ROW]]
        lines.append(f"    R{r} : ARRAY[0..{len(row) - 1}] OF LREAL := [")
        chunks = [
            ", ".join(row[k : k + ST_VALUES_PER_LINE])
            for k in range(0, len(row), ST_VALUES_PER_LINE)
        ]
        lines.append("        " + ",\n        ".join(chunks) + "];")
    lines.append("END_VAR")
    lines.append(f"IF i < 0 OR i > {n - 1} THEN")
    lines.append(f"    {func} := {_st_float(-math.inf)};")
    lines.append("    RETURN;")
    lines.append("END_IF;")
    lines.append(f"CASE i / {ST_TABLE_ROW} OF")
    for r, _ in enumerate(rows):
        lines.append(f"    {r}: {func} := R{r}[i MOD {ST_TABLE_ROW}];")
    lines.append("END_CASE;")
    lines.append("END_FUNCTION")
    return lines


def render_core_c(
    prog: CoreProgram,
    header_name: str | None,
    banner: str,
    public_sizes: dict[str, dict[str, int]] | None = None,
) -> str:
    """The C99 source: tables, static core functions, then the public roots."""
    sizes = public_sizes or {}
    lines = [f"/* {line} */" if line else "" for line in banner.splitlines()]
    lines += [
        "#ifdef RTAPI /* inside a LinuxCNC component */",
        '#include "rtapi_math.h"',
        "#else",
        "#include <math.h>",
        "#endif",
        "#ifndef NAN",
        '#define NAN (__builtin_nan(""))',
        "#endif",
        "#ifndef INFINITY",
        "#define INFINITY (__builtin_inf())",
        "#endif",
        "#if !defined(__GNUC__) || defined(__clang__)",
        "#pragma STDC FP_CONTRACT OFF /* GCC: -std=c99 turns contraction off */",
        "#endif",
    ]
    if header_name:
        lines.append(f'#include "{header_name}"')
    elif any(f.kinds.get(STRUCT_PARAM) == "struct" for f in prog.fns.values()):
        lines += [struct_c()]
    lines.append("")
    for name, values in prog.tables.items():
        items = ", ".join(_c_float(float(v)) for v in values)
        lines.append(f"static const double ph_{name}[{len(values)}] = {{{items}}};")
    uses_abs = any(
        isinstance(n, ast.Call) and isinstance(n.func, ast.Name) and n.func.id == "abs"
        for f in prog.fns.values()
        for n in ast.walk(f.node)
    )
    lines += (
        ["", "static double ph_fabs(double x) { return x < 0.0 ? -x : x; }"] if uses_abs else []
    )
    lines.append("")
    internal = [n for n in prog.order if n not in prog.roots]
    for n in internal:
        lines.append(f"static {_CPrinter(prog, prog.fns[n]).signature()};")
    for n in [*internal, *prog.roots]:
        f = prog.fns[n]
        pr = _CPrinter(prog, f)
        lines.append("")
        if f.doc:
            lines.append("/* " + _comment(f.doc.splitlines()[0]) + " */")
        static = "" if n in prog.roots else "static "
        lines.append(static + pr.signature(sizes.get(f.cname)))
        lines.append("{")
        lines += pr.body()
        lines.append("}")
    return "\n".join(lines) + "\n"


def struct_c() -> str:
    fields = "\n".join(f"    double {name};" for name in _struct_fields())
    return f"typedef struct {{\n{fields}\n}} {STRUCT_TYPE};"


def prototypes_c(prog: CoreProgram, public_sizes: dict[str, dict[str, int]]) -> list[str]:
    """The public prototypes with their first docstring lines as comments."""
    out = []
    for n in prog.roots:
        f = prog.fns[n]
        doc = _comment(" ".join(f.doc.split()))
        if doc:
            out.append(f"/* {doc} */")
        out.append(_CPrinter(prog, f).signature(public_sizes.get(f.cname)) + ";")
        out.append("")
    return out


_ST_ATAN2 = """(* atan2(y, x) in rad, from ATAN: the C library's quadrants. *)
FUNCTION {name} : LREAL
VAR_INPUT
    y, x : LREAL;
END_VAR
IF x > 0.0 THEN
    {name} := ATAN(y / x);
ELSIF x < 0.0 THEN
    IF y >= 0.0 THEN
        {name} := ATAN(y / x) + 3.141592653589793;
    ELSE
        {name} := ATAN(y / x) - 3.141592653589793;
    END_IF;
ELSIF y > 0.0 THEN
    {name} := 1.5707963267948966;
ELSIF y < 0.0 THEN
    {name} := -1.5707963267948966;
ELSE
    {name} := 0.0;
END_IF;
END_FUNCTION
"""


def render_core_st(
    prog: CoreProgram,
    banner: str,
    names: STNames,
    public_sizes: dict[str, dict[str, int]] | None = None,
) -> str:
    """The Structured Text, every name declared before its use: the types (the guard's state
    record, one fixed-length array type per length), the table readers, the atan2 helper,
    then the functions, each after the functions it calls.

    Only edition-2 forms are written: fixed-length arrays (no ``ARRAY[*]``), unsigned or plain
    constants in initialisers, and each export's own names (:class:`STNames`).
    """
    sizes, pinned = prog.array_sizes(public_sizes or {})
    lines = [f"(* {_comment(line)} *)" for line in banner.splitlines() if line]
    lengths = sorted({*sizes.values(), *pinned.values()})
    for n in lengths:  # one type per TYPE block: TwinCAT takes no more
        lines += ["TYPE", f"    {names.vec(n)} : ARRAY[0..{n - 1}] OF LREAL;", "END_TYPE", ""]
    if any(f.kinds.get(STRUCT_PARAM) == "struct" for f in prog.fns.values()):
        lines += ["TYPE", f"    {STRUCT_TYPE} :", "    STRUCT"]
        lines += [f"        {name} : LREAL;" for name in _struct_fields()]
        lines += ["    END_STRUCT;", "END_TYPE", ""]
    for name, values in prog.tables.items():
        if any(f.kinds.get(name) == "table" for f in prog.fns.values()):
            lines += _st_table_reader(names, name, values)
            lines.append("")
    uses_atan2 = "atan2" in "".join(ast.unparse(f.node) for f in prog.fns.values())
    if uses_atan2:
        lines.append(_ST_ATAN2.format(name=names.atan2))
    for fn_name in prog.callees_first():
        lines += _STPrinter(prog, prog.fns[fn_name], names, sizes, pinned).function()
        lines.append("")
    return "\n".join(lines)
