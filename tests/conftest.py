"""Shared fixtures: the paper's head, seeded random poses, the paper's tables, one report."""

from __future__ import annotations

import csv
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from powerhead.robot.head import Head

DATA = Path(__file__).parent / "data"


def read_table(name: str) -> list[dict[str, float]]:
    """Rows of a CSV in tests/data (comment lines start with #), values as floats."""
    with (DATA / name).open(encoding="utf-8") as fh:
        lines = [ln for ln in fh if ln.strip() and not ln.startswith("#")]
    return [{k: float(v) for k, v in row.items()} for row in csv.DictReader(lines)]


@pytest.fixture(scope="session")
def head() -> Head:
    return Head()


@pytest.fixture(scope="session")
def random_poses() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """10^4 seeded poses: z_platform 0.55-0.80 m, θ 0-45°, ψ 0-360° (m, rad)."""
    rng = np.random.default_rng(20240611)
    n = 10_000
    z = rng.uniform(0.55, 0.80, n)
    theta = np.radians(rng.uniform(0.0, 45.0, n))
    psi = rng.uniform(0.0, 2.0 * np.pi, n)
    # A few exact special cases: θ = 0 and ψ on the axes.
    theta[:10] = 0.0
    psi[10:20] = np.radians([0, 90, 180, 270, 360 - 1e-9, 30, 150, 210, 330, 45])
    return z, theta, psi


def compile_c_check(tmp_path: Path, source: str, function: str = "powerhead_check") -> Path:
    """Build a generated check with a main that reads (q1, q2, q3) doubles and prints 0/1 of
    ``function``."""
    gcc = shutil.which("gcc")
    assert gcc, "gcc is required for the controller-code test"
    (tmp_path / "check.c").write_text(source)
    (tmp_path / "main.c").write_text(
        "#include <stdio.h>\n"
        f"int {function}(double, double, double);\n"
        "int main(void) { double q[3];\n"
        f"  while (fread(q, sizeof(double), 3, stdin) == 3) putchar('0' + {function}(q[0], q[1], q[2]));\n"
        "  return 0; }\n"
    )
    exe = tmp_path / "check"
    subprocess.run(
        [
            gcc,
            "-std=c99",
            "-O2",
            "-Wall",
            "-Werror",
            str(tmp_path / "check.c"),
            str(tmp_path / "main.c"),
            "-lm",
            "-o",
            str(exe),
        ],
        check=True,
    )
    return exe


def build_core_library(tmp: Path, header: str, source: str) -> Path:
    """The generated C core built as a shared library with gcc -Wall -Wextra -Werror."""
    gcc = shutil.which("gcc")
    assert gcc, "gcc is required for the controller core tests"
    (tmp / "powerhead_core.h").write_text(header)
    (tmp / "powerhead_core.c").write_text(source)
    lib = tmp / "libpowerhead_core.so"
    subprocess.run(
        [gcc, "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-shared", "-fPIC",
         str(tmp / "powerhead_core.c"), "-lm", "-o", str(lib)],
        check=True,
    )  # fmt: skip
    return lib


def run_c_check(exe: Path, q: np.ndarray) -> np.ndarray:
    """The built check's decisions on legs ``q`` (N, 3) in m."""
    data = np.ascontiguousarray(q, dtype="<f8").tobytes()
    out = subprocess.run([str(exe)], input=data, capture_output=True, check=True).stdout
    return np.frombuffer(out, dtype=np.uint8) == ord("1")


@pytest.fixture(scope="session")
def report_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """One coarse report of the paper's head, built once for the tests that read it (the report
    and figure tests); they must not write into it."""
    from powerhead.app.cli import main

    out = tmp_path_factory.mktemp("report")
    argv = ["report", "--out", str(out), "--samples", "100000", "--resolution", "coarse", "--quiet"]
    assert main(argv) == 0
    return out
