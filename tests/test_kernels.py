"""Kernels run as plain Python for small work and as numba's compiled code otherwise, with the
same answer: bit for bit on programs, and where plain Python would raise (sin of inf) the
call is run under numba."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
from conftest import DATA

from powerhead import kernels
from powerhead.app.external.nc_check import check_nc_file
from powerhead.limits.paths.machine_kernel import machine_batch, machine_params
from powerhead.robot.head import Head

PROGRAMS = ["arc_xz.ngc", "helix.ngc", "fast_tilt.ngc", "offsets.ngc", "inch.ngc"]
WORLD = [[0.0, 0.0, 0.0, 10.0, 5.0], [1.0, 2.0, 3.0, np.inf, 0.0], [0.0, 0.0, 0.0, 0.0, 90.0]]

CHILD = textwrap.dedent(
    """
    import json, sys
    import numpy as np
    from powerhead import kernels
    from powerhead.app.external.nc_check import check_nc_file
    from powerhead.limits.paths.machine_kernel import machine_batch, machine_params
    from powerhead.robot.head import Head

    out = {}
    for path in sys.argv[2:]:
        r = check_nc_file(path)
        out[path] = [r.joints.tolist(), r.min_margin.tolist(), r.samples.t.tolist(),
                     r.leg_speed.tolist(), r.binding.tolist()]
    out["numba after programs"] = "numba" in sys.modules
    head = Head()
    world = np.array(json.loads(sys.argv[1]))
    n = world.shape[0]
    joints, margins = np.empty((n, 5)), np.empty((22, n))
    reach, small, row = np.empty(n, bool), np.empty(n), np.empty(n, np.intp)
    kernels.run_small(machine_batch, True, machine_params(head), head.a, head.e,
                      head.limits.q_min, 1.3, world, np.zeros(n), joints, margins, reach,
                      small, row)
    out["batch"] = [joints.tolist(), margins.tolist(), reach.tolist(), small.tolist()]
    out["numba after inf"] = "numba" in sys.modules
    print(json.dumps(out))
    """
)


def _same(a: object, b: object) -> bool:
    return bool(np.array_equal(np.asarray(a), np.asarray(b), equal_nan=True))


def test_plain_python_kernels_give_numbas_answer() -> None:
    paths = [str(DATA / "nc" / p) for p in PROGRAMS]
    got = subprocess.run(
        [sys.executable, "-c", CHILD, json.dumps(WORLD), *paths],
        capture_output=True, text=True, check=True, timeout=120,
    )  # fmt: skip
    child = json.loads(got.stdout)
    # The small programs ran without numba; the infinite angle sent that one call to numba.
    assert child["numba after programs"] is False
    assert child["numba after inf"] is True
    kernels.switch_on()
    for path in paths:
        r = check_nc_file(path)
        mine = [r.joints, r.min_margin, r.samples.t, r.leg_speed, r.binding]
        for k, (a, b) in enumerate(zip(child[path], mine, strict=True)):
            assert _same(a, b) if k < 4 else list(a) == b.tolist(), (path, k)
    head = Head()
    world = np.array(WORLD)
    n = world.shape[0]
    joints, margins = np.empty((n, 5)), np.empty((22, n))
    reach, small, row = np.empty(n, bool), np.empty(n), np.empty(n, np.intp)
    machine_batch(machine_params(head), head.a, head.e, head.limits.q_min, 1.3, world,
                  np.zeros(n), joints, margins, reach, small, row)  # fmt: skip
    for a, b in zip(child["batch"], [joints, margins, reach, small], strict=True):
        assert _same(a, b)
    assert reach.tolist() == [True, False, False]


def test_numba_cache_is_named_by_the_whole_source(tmp_path: Path) -> None:
    """numba keys a cached function on its own file only; powerhead keeps the cache in a folder
    named by a digest of the kernels' files and the modules they import from, so a change in a
    callee's module (the guard's settings layout, say) can never leave a caller's old compiled
    code in use, while a change elsewhere (the CLI) keeps the cache."""
    import os

    import numba

    from powerhead.kernels import cache_folder, source_digest, switch_on

    (tmp_path / "a.py").write_text(
        "from powerhead.kernels import kernel\nfrom powerhead.sub.b import Y\n"
    )
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "b.py").write_text("Y = 2\n")
    (tmp_path / "cli.py").write_text("print('hello')\n")
    first = source_digest(tmp_path)
    (tmp_path / "cli.py").write_text("print('hello, world')\n")  # no kernel reads it
    assert source_digest(tmp_path) == first
    (tmp_path / "sub" / "b.py").write_text("Y = 3\n")  # a kernel's constant changes
    assert source_digest(tmp_path) != first
    switch_on()
    if not os.environ.get("NUMBA_CACHE_DIR"):
        assert numba.config.CACHE_DIR == str(cache_folder())
        assert cache_folder().name == f"numba-{source_digest()}"
