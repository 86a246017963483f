"""The memory of every command on the largest input its caps accept (``powerhead bench --memory``).

Each case writes its input at the cap (rows: :data:`~powerhead.app.files.table_io.MAX_ROWS`; program
bytes: :data:`~powerhead.app.external.rs274.MAX_PROGRAM_BYTES`; samples of a program:
:data:`~powerhead.limits.paths.nc_program.MAX_SAMPLES`; path poses:
:data:`~powerhead.limits.paths.path_check.MAX_PATH_POSES`; ``--samples``: 5·10⁶; the finest
workspace), runs the command in a session of its own and records the peak resident memory of
the whole session: the sum of VmRSS over its processes (rs274, Dask workers) polled every
20 ms, and the command's own ``ru_maxrss``, whichever is larger. Sizes scale down with
``scale`` for the tests; at ``scale = 1`` they are the caps.

Units: MB (10⁶ bytes), s.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

#: What every command must stay under at its caps, MB.
LIMIT_MB = 2000.0


@dataclass(frozen=True)
class Case:
    """One command at one cap: ``make(folder, scale)`` writes its inputs and returns the argv."""

    name: str
    cap: str
    make: Callable[[Path, float], list[str]]
    statuses: frozenset[int] = frozenset({0, 1})


@dataclass(frozen=True)
class Measured:
    """A case's outcome: exit status, peak resident MB of its session, wall seconds."""

    name: str
    cap: str
    status: int
    peak_mb: float
    seconds: float
    expected: bool


def _rows(scale: float) -> int:
    from powerhead.app.files.table_io import MAX_ROWS

    return max(10, int(MAX_ROWS * scale))


def _legs(folder: Path, n: int, t: bool = False) -> Path:
    rng = np.random.default_rng(5)
    q = rng.uniform(0.60, 0.80, size=(n, 3))
    path = folder / f"legs_{n}{'_t' if t else ''}.csv"
    if t:
        data = np.column_stack([np.arange(n) * 1e-3, q])
        np.savetxt(path, data, fmt="%.6f", delimiter=",", header="t,q1,q2,q3", comments="")
    else:
        np.savetxt(path, q, fmt="%.6f", delimiter=",", header="q1,q2,q3", comments="")
    return path


def _poses(folder: Path, n: int, step_mm: float) -> Path:
    """``n`` poses, consecutive ones ``step_mm`` apart in z_tool (a zig-zag), the tool axis
    turning slowly (θ 5..15°, ψ 0.01° a row)."""
    k = np.arange(n)
    z = 1.15 + step_mm * 1e-3 * np.abs(k % 20 - 10.0)
    data = np.column_stack([z, 10.0 + 5.0 * np.sin(k / 1000.0), (k * 0.01) % 360.0])
    path = folder / f"poses_{n}.csv"
    np.savetxt(path, data, fmt="%.6f", delimiter=",", header="z_tool,theta_deg,psi_deg",
               comments="")  # fmt: skip
    return path


def _check(folder: Path, scale: float) -> list[str]:
    return ["check", "--legs", str(_legs(folder, _rows(scale))), "--out", str(folder / "c.csv")]


def _fk(folder: Path, scale: float) -> list[str]:
    return ["fk", "--legs", str(_legs(folder, _rows(scale))), "--out", str(folder / "f.csv")]


def _ik(folder: Path, scale: float) -> list[str]:
    return ["ik", "--poses", str(_poses(folder, _rows(scale), 1.0)), "--out", str(folder / "i.csv")]


def _replay(folder: Path, scale: float) -> list[str]:
    return ["replay", str(_legs(folder, _rows(scale), t=True)), "--out", str(folder / "r")]


def _path(folder: Path, scale: float) -> list[str]:
    from powerhead.limits.paths.path_check import MAX_PATH_POSES

    # Rows at the row cap, each step long enough that the dense path nears its pose cap.
    rows = _rows(scale)
    per_row = max(1, int(0.9 * MAX_PATH_POSES * scale / rows))
    return ["path", str(_poses(folder, rows, float(per_row))), "--step-mm", "1"]


def _nc_bytes(folder: Path, scale: float) -> list[str]:
    from powerhead.app.external.rs274 import MAX_PROGRAM_BYTES

    # Short feed moves padded with comments, up to the byte cap.
    budget = int(MAX_PROGRAM_BYTES * scale) - 200
    line = "G1 X{:.3f} Y{:.3f} (" + "p" * 16 + ")\n"
    n = budget // len(line.format(-99.999, -99.999))
    k = np.arange(n)
    x, y = 50.0 * np.sin(k / 2000.0), 50.0 * np.cos(k / 3000.0)
    body = "".join(line.format(a, b) for a, b in zip(x.tolist(), y.tolist(), strict=True))
    path = folder / "bytes.ngc"
    path.write_text(f"G21 G90 G94 F3000\n{body}M2\n", encoding="utf-8")
    return ["nc", str(path), "--out", str(folder / "nb")]


def _nc_samples(folder: Path, scale: float) -> list[str]:
    from powerhead.limits.paths.nc_program import MAX_SAMPLES

    # Long feed moves (181 mm), 1 mm steps, the samples just under their cap (which counts
    # two a step, for the blends).
    moves = max(2, int(0.49 * MAX_SAMPLES * scale / 181.0))
    lines = [
        f"G1 X{90.0 if k % 2 else -90.0:.1f} Y{(k % 5) * 10.0 - 20.0:.1f}" for k in range(moves)
    ]
    path = folder / "samples.ngc"
    path.write_text("G21 G90 G94 F6000\n" + "\n".join(lines) + "\nM2\n", encoding="utf-8")
    return ["nc", str(path), "--out", str(folder / "ns")]


def _samples(scale: float) -> str:
    return str(max(1000, int(5_000_000 * scale)))


def _evaluate(folder: Path, scale: float) -> list[str]:
    return ["evaluate", "--samples", _samples(scale)]


def _resolution(scale: float) -> str:
    return "fine" if scale >= 1.0 else "coarse"


def _workspace(folder: Path, scale: float) -> list[str]:
    return ["workspace", "--resolution", _resolution(scale), "--out", str(folder / "ws"), "--quiet"]


def _view(folder: Path, scale: float) -> list[str]:
    ws = folder / "ws"
    if not (ws / "workspace.npz").exists():
        subprocess.run(
            [sys.executable, "-m", "powerhead.app.cli", *_workspace(folder, scale)],
            check=True, stdout=subprocess.DEVNULL,
        )  # fmt: skip
    return ["view", "--workspace", str(ws), "--html", str(folder / "view.html")]


def _view_replay(folder: Path, scale: float) -> list[str]:
    legs = _legs(folder, _rows(scale), t=True)
    return ["view", "--replay", str(legs), "--html", str(folder / "replay.html")]


def _view_path(folder: Path, scale: float) -> list[str]:
    poses = _poses(folder, _rows(scale), 1.0)
    return ["view", "--path", str(poses), "--html", str(folder / "path.html")]


def _report(folder: Path, scale: float) -> list[str]:
    return ["report", "--samples", _samples(scale), "--resolution", _resolution(scale),
            "--out", str(folder / "report"), "--quiet"]  # fmt: skip


def _validate(folder: Path, scale: float) -> list[str]:
    return ["validate", "--poses", str(max(10, int(100_000 * scale)))]


def _head(folder: Path, scale: float) -> list[str]:
    """The paper's head file padded with comments to the head-file cap."""
    from powerhead.robot.head import Head
    from powerhead.robot.head_file import MAX_HEAD_BYTES, dumps

    text = dumps(Head())
    pad = int(MAX_HEAD_BYTES * min(scale, 1.0)) - len(text.encode()) - 1
    comment = "#" + "c" * 98 + "\n"
    path = folder / "big_head.toml"
    path.write_text(comment * (pad // len(comment)) + text, encoding="utf-8")
    return ["export-linuxcnc", "--head", str(path), "--out", str(folder / "lcnc")]


def _urdf(folder: Path, scale: float) -> list[str]:
    return ["urdf", "--out", str(folder / "head.urdf")]


def _thresholds(folder: Path, scale: float) -> list[str]:
    return ["thresholds", "--z-platform-range", "0.624", "0.754", "--theta-max-deg", "39"]


def _export_check(folder: Path, scale: float) -> list[str]:
    return ["export-check", "--lang", "st", "--method", "certified", "--out", str(folder / "c.st")]


def _design(folder: Path, scale: float) -> list[str]:
    """Four designs on one worker: a sweep's client and worker, not its cap (see CASES)."""
    spec = folder / "spec.toml"
    spec.write_text(
        '[parameters]\na = [0.23, 0.28]\n\n[sampling]\nmethod = "lhs"\nn = 4\nseed = 3\n\n'
        '[objectives]\nmaximize = ["dexterous_volume_l"]\n\n[metrics]\nsamples = 2000\n',
        encoding="utf-8",
    )
    return ["design", str(spec), "--out", str(folder / "d"), "--workers", "1", "--quiet"]


#: Every command with an input a cap bounds, at that cap; ``design`` runs four designs (its cap,
#: 10⁵ designs, takes days: its client keeps a row per design, each worker one design at a time).
CASES = (
    Case("check --legs", "rows", _check),
    Case("fk --legs", "rows", _fk),
    Case("ik --poses", "rows", _ik),
    Case("replay", "rows", _replay),
    Case("path", "rows and dense poses", _path),
    Case("nc (bytes)", "program bytes", _nc_bytes),
    Case("nc (samples)", "samples", _nc_samples),
    Case("evaluate", "--samples", _evaluate),
    Case("workspace", "finest resolution", _workspace),
    Case("view --workspace", "finest workspace", _view),
    Case("view --replay", "rows", _view_replay),
    Case("view --path", "rows", _view_path),
    Case("report", "--samples, finest resolution", _report),
    Case("validate", "--poses", _validate),
    Case("export-linuxcnc --head", "head-file bytes", _head),
    Case("urdf", "no input", _urdf),
    Case("thresholds", "no input", _thresholds),
    Case("export-check", "no input", _export_check),
    Case("design", "4 designs, 1 worker (not its cap)", _design),
)


def _session_rss_mb(sid: int) -> float:
    total = 0
    for status in Path("/proc").glob("[0-9]*/status"):
        try:
            if os.getsid(int(status.parent.name)) != sid:
                continue
            for line in status.read_text().splitlines():
                if line.startswith("VmRSS:"):
                    total += int(line.split()[1])
        except (OSError, ValueError):
            continue
    return total * 1.024e-3  # KiB to MB


def measure(case: Case, folder: Path, scale: float) -> Measured:
    """Run ``case`` at ``scale`` of its cap in ``folder``; its peak memory and status."""
    argv = case.make(folder, scale)
    start = time.perf_counter()
    proc = subprocess.Popen(
        [sys.executable, "-m", "powerhead.app.cli", *argv], cwd=folder,
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True,
    )  # fmt: skip
    peak, done = [0.0], threading.Event()

    def poll() -> None:
        while not done.is_set():
            peak[0] = max(peak[0], _session_rss_mb(proc.pid))
            done.wait(0.02)

    watcher = threading.Thread(target=poll, daemon=True)
    watcher.start()
    _, status, usage = os.wait4(proc.pid, 0)
    done.set()
    watcher.join()
    proc.returncode = os.waitstatus_to_exitcode(status)
    seconds = time.perf_counter() - start
    mb = max(peak[0], usage.ru_maxrss / 1000.0 * 1.024)
    return Measured(
        case.name, case.cap, proc.returncode, mb, seconds, proc.returncode in case.statuses
    )


def run_memory(scale: float = 1.0, progress: Callable[[str], None] | None = None) -> list[Measured]:
    """Every case of :data:`CASES` at ``scale`` (1: the caps), each in a fresh folder."""
    if not 0.0 < scale <= 1.0 or not math.isfinite(scale):
        raise ValueError(f"scale {scale} must be in (0, 1]")
    out = []
    with tempfile.TemporaryDirectory(prefix="powerhead-memory-") as tmp:
        for k, case in enumerate(CASES):
            folder = Path(tmp) / f"case{k}"
            folder.mkdir()
            if progress:
                progress(case.name)
            out.append(measure(case, folder, scale))
    return out


def render_memory(rows: list[Measured]) -> str:
    """A plain table: command, cap, exit status, peak MB against :data:`LIMIT_MB`, seconds."""
    lines = [
        f"{'command':<24} {'at its cap of':<30} {'exit':>4} {'peak MB':>8} {'s':>7}  verdict",
    ]
    for r in rows:
        ok = r.expected and r.peak_mb < LIMIT_MB
        lines.append(
            f"{r.name:<24} {r.cap:<30} {r.status:>4} {r.peak_mb:>8.0f} {r.seconds:>7.1f}  "
            f"{'ok' if ok else 'FAIL'}"
        )
    return "\n".join(lines)
