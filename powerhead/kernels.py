"""Kernels that cost nothing until they run: numba for real work, plain Python for a few samples.

Every compiled function of powerhead is written in the core subset (see
:mod:`powerhead.limits.controller.core`) and decorated with :func:`kernel` instead of
``numba.njit``. Importing a kernel module does not import numba: numba, its LLVM target and the
libraries it loads take over a second to start in each process, more than a small job needs.

- A call outside :func:`run_small` switches numba on for the whole process: every kernel gets
  its ``numba.njit`` dispatcher (compiled, or loaded from numba's on-disk cache, on its first
  call), and every module global that names a kernel, or :func:`prange`, is rebound to the
  dispatcher, or to ``numba.prange``, so that compiled kernels call compiled kernels.
- numba's on-disk cache is kept in a folder named by a digest of the kernels' source files
  and the modules they import from (:func:`cache_folder`): numba keys a cached function on its
  own file alone, so a kernel whose callee in another module changed would otherwise load the
  old compiled code.
- :func:`run_small` runs a kernel as the Python it is written in, its callees too, while numba
  is off: the same IEEE double arithmetic, the same libm. Where Python would raise and numba
  (``error_model="numpy"``) gives inf or NaN (a division by zero, ``math.sqrt`` of a negative,
  an overflow), the call is run again under numba, so both give one answer. The kernels it is
  used for write their outputs from their inputs only, so the second run overwrites the
  first's partial outputs.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import os
import re
import shutil
import sys
import threading
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import Any

import numpy as np

#: What plain Python raises where a numba kernel (error_model="numpy") returns inf or NaN.
PYTHON_ONLY_ERRORS = (ArithmeticError, ValueError)

_LOCK = threading.RLock()
_KERNELS: list[Kernel] = []
_state = threading.local()
_numba_on = False


def prange(*args: int) -> Iterable[int]:
    """``range`` in plain Python, rebound to ``numba.prange`` when numba switches on."""
    return range(*args)


_PLAIN_PRANGE = prange


class Kernel:
    """A core function: its Python (``py_func``) and, once numba is on, its dispatcher."""

    def __init__(self, fn: Callable[..., Any], options: dict[str, Any]) -> None:
        self.py_func = fn
        self.options = options
        self.dispatcher: Any = None
        functools.update_wrapper(self, fn)

    def __call__(self, *args: Any) -> Any:
        if getattr(_state, "python", False) and not _numba_on:
            return self.py_func(*args)
        if self.dispatcher is None:
            switch_on()
        return self.dispatcher(*args)

    def __repr__(self) -> str:
        return f"<kernel {self.py_func.__module__}.{self.py_func.__qualname__}>"


def kernel(fn: Callable[..., Any] | None = None, **options: Any) -> Any:
    """``@kernel`` or ``@kernel(cache=True, parallel=True, error_model="numpy")``: the
    options are numba.njit's. Once numba is on, the dispatcher itself is returned."""

    def wrap(f: Callable[..., Any]) -> Any:
        with _LOCK:
            if _numba_on:
                import numba

                return numba.njit(**options)(f)
            k = Kernel(f, options)
            _KERNELS.append(k)
            return k

    return wrap(fn) if fn is not None else wrap


def table_predicate(fn: Callable[..., Any]) -> Callable[..., Any]:
    """Mark a core function of one constant table (returning 0 or 1) whose value the code
    generator takes at generation time (:mod:`powerhead.limits.controller.core`): under
    ``if pred(p) == 1:`` it keeps only the branch the table takes. Apply it under ``@kernel``."""
    fn._table_predicate = True  # type: ignore[attr-defined]
    return fn


def is_on() -> bool:
    """Whether numba is on in this process (its start-up is already paid)."""
    return _numba_on


def switch_on() -> None:
    """Import numba, give every kernel its dispatcher and rebind the modules' globals."""
    global _numba_on
    with _LOCK:
        if _numba_on:
            return
        import numba

        if not os.environ.get("NUMBA_CACHE_DIR"):  # the user's own choice stands
            numba.config.CACHE_DIR = str(cache_folder())  # type: ignore[attr-defined]
        plain = _PLAIN_PRANGE
        for k in _KERNELS:
            k.dispatcher = numba.njit(**k.options)(k.py_func)
        for module in list(sys.modules.values()):
            names = getattr(module, "__dict__", None)
            if not isinstance(names, dict) or not _ours(module):
                continue
            for name, value in list(names.items()):
                if isinstance(value, Kernel):
                    names[name] = value.dispatcher
                elif value is plain:
                    names[name] = numba.prange
        _numba_on = True


#: The folder of the package's source (its subpackages are links to the top-level folders).
_PACKAGE = Path(__file__).resolve().parent


#: The powerhead modules a source file imports from (``from powerhead.x.y import ...``).
_IMPORTS = re.compile(r"^\s*from (powerhead(?:\.\w+)+) import", re.MULTILINE)


def source_digest(root: Path = _PACKAGE) -> str:
    """SHA-256 (16 hex digits), by path and content, of the ``.py`` files under ``root``
    (links followed) that define kernels (they import :mod:`powerhead.kernels`) and of the
    modules those import from: what a compiled kernel can depend on (its callees and the
    constants it reads), so that editing the CLI or a report does not recompile them."""
    h = hashlib.sha256()
    sources: dict[str, Path] = {}
    texts: dict[Path, bytes] = {}
    for folder, dirs, names in os.walk(root, followlinks=True):
        dirs[:] = sorted(d for d in dirs if d != "__pycache__")
        for n in names:
            if n.endswith(".py"):
                path = Path(folder) / n
                parts = path.relative_to(root).with_suffix("").parts
                dotted = ".".join(("powerhead", *parts)).removesuffix(".__init__")
                sources[dotted] = path
                texts[path] = path.read_bytes()
    files: set[Path] = set()
    for path, raw in texts.items():
        text = raw.decode("utf-8")
        if "from powerhead.kernels import" in text:
            files.add(path)
            files.update(sources[m] for m in _IMPORTS.findall(text) if m in sources)
    for path in sorted(files):
        h.update(str(path.relative_to(root)).encode("utf-8") + b"\0")
        h.update(texts[path])
    return h.hexdigest()[:16]


def cache_folder() -> Path:
    """numba's cache folder for this source: ``__pycache__/numba-<digest>`` beside the package
    (the user cache folder when that cannot be written); older digests' folders are removed."""
    base = _PACKAGE / "__pycache__"
    if not os.access(_PACKAGE, os.W_OK) or (base.exists() and not os.access(base, os.W_OK)):
        from powerhead.user_cache import cache_dir

        base = cache_dir() / "numba"
    folder = base / f"numba-{source_digest()}"
    if not folder.is_dir():
        for old in base.glob("numba-*") if base.is_dir() else ():
            shutil.rmtree(old, ignore_errors=True)  # another source's code: never loaded again
        folder.mkdir(parents=True, exist_ok=True)
    return folder


def _ours(module: Any) -> bool:
    name = getattr(module, "__name__", "") or ""
    return name == "powerhead" or name.startswith("powerhead.")


@contextlib.contextmanager
def _python() -> Iterator[None]:
    previous = getattr(_state, "python", False)
    _state.python = True
    try:
        with np.errstate(all="ignore"):  # numba's error_model="numpy" is silent too
            yield
    finally:
        _state.python = previous


def run_small(fn: Any, small: bool, *args: Any) -> Any:
    """``fn(*args)``, as plain Python when ``small`` and numba is off (see the module
    docstring), else under numba."""
    if small and not _numba_on and isinstance(fn, Kernel):
        try:
            with _python():
                return fn.py_func(*args)
        except PYTHON_ONLY_ERRORS:
            pass
    return fn(*args)
