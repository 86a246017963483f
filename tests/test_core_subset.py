"""The core subset's translator: each construct it refuses is refused with its function, file
and line; functions are keyed by module and name, so two of one name stay two."""

from __future__ import annotations

import ctypes
import subprocess
from pathlib import Path

import numpy as np
import pytest
from core_subset_cases import REFUSED, powerhead_twins

from powerhead.exceptions import CoreSubsetError
from powerhead.limits.controller.core import CoreProgram, render_core_c

CASES = Path(__file__).with_name("core_subset_cases.py")


@pytest.mark.parametrize("fn", list(REFUSED), ids=[f.__name__ for f in REFUSED])
def test_each_construct_outside_the_subset_is_refused(fn: object) -> None:
    with pytest.raises(CoreSubsetError) as caught:
        CoreProgram((fn,), {"p": np.zeros(1)})
    message = str(caught.value)
    assert REFUSED[fn] in message  # type: ignore[index]
    if "numba-compiled" not in message and "public name" not in message:
        # the function and where it is: this file and a line inside the function
        name = fn.__name__  # type: ignore[attr-defined]
        assert f"core function core_subset_cases.{name}" in message
        line = int(message.split(f"({CASES}:")[1].split(")")[0])
        source = CASES.read_text(encoding="utf-8").splitlines()
        start = next(i for i, text in enumerate(source, 1) if text.startswith(f"def {name}("))
        assert start <= line <= start + 8, (message, start)


def test_two_functions_of_one_name_in_two_modules_stay_two(tmp_path: Path) -> None:
    """core_subset_cases._twin (q1 + 1) and core_subset_twin._twin (q1 + 2) are both called by
    one public function: the C has both, under two names, and computes with each."""
    prog = CoreProgram((powerhead_twins,), {"p": np.zeros(1)})
    names = {f.name: f.cname for f in prog.fns.values()}
    assert set(names) == {"core_subset_cases._twin", "core_subset_twin._twin",
                          "core_subset_cases.powerhead_twins"}  # fmt: skip
    assert len(set(names.values())) == 3 and "ph_twin" in names.values()
    source = tmp_path / "twins.c"
    source.write_text(render_core_c(prog, None, "twins"), encoding="utf-8")
    library = tmp_path / "twins.so"
    subprocess.run(["cc", "-std=c99", "-O1", "-shared", "-fPIC", "-o", str(library),
                    str(source), "-lm"], check=True)  # fmt: skip
    fn = ctypes.CDLL(str(library)).powerhead_twins
    fn.restype = ctypes.c_double
    fn.argtypes = [ctypes.c_double]
    assert fn(0.5) == pytest.approx(1.5 * 10.0 + 2.5, abs=1e-12)
