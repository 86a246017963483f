"""The sweep on a Dask cluster: designs drawn (grid, Latin hypercube) or proposed by NSGA-II,
evaluated in parallel on the workers, each row appended to the results file as it arrives.

By default the cluster is a ``LocalCluster`` on this machine (one single-threaded worker process
per core, its dashboard on 127.0.0.1); ``scheduler="tcp://HOST:PORT"`` runs the same code on an
existing cluster. Each worker compiles (or loads from numba's on-disk cache) the kernels once,
through a worker plugin. A worker that dies loses only the designs in flight: the scheduler
runs them again elsewhere, and the results file keeps each design once. With ``resume`` the
designs already in the file are not evaluated again.
"""

from __future__ import annotations

import csv
import itertools
import os
import re
import socket
import stat
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from distributed.diagnostics.plugin import WorkerPlugin

from powerhead.app.design.metrics import design_id, evaluate_design, warm
from powerhead.app.design.spec import METRICS, DesignSpec
from powerhead.app.files.reaper import Scratch
from powerhead.exceptions import InputError

#: The results file: one row per design, appended as results arrive.
RESULTS = "results.csv"
#: How long a scheduler has to answer, s.
CONNECT_SECONDS = 20
_ADDRESS = re.compile(r"(tcp|tls)://(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9.-]+):([0-9]{1,5})\Z", re.ASCII)


def _probe(address: str) -> None:
    """InputError unless ``address`` is a scheduler address (:func:`check_scheduler`) and, for
    tcp://, the scheduler answers: a Dask scheduler sends its handshake as
    soon as it accepts a connection; a server that accepts and stays silent would hang the
    client for ever."""
    scheme, host, port = check_scheduler(address)
    if scheme != "tcp":
        return
    try:
        with socket.create_connection((host, port), timeout=CONNECT_SECONDS) as sock:
            sock.settimeout(CONNECT_SECONDS)
            if not sock.recv(1):
                raise InputError("--scheduler", address, "closed the connection at once")
    except TimeoutError:
        raise InputError(
            "--scheduler", address,
            f"accepts connections but sent no Dask handshake in {CONNECT_SECONDS} s",
        ) from None  # fmt: skip
    except OSError as exc:
        raise InputError("--scheduler", address, f"cannot be reached ({exc})") from exc


def check_scheduler(address: str) -> tuple[str, str, int]:
    """(scheme, host, port) of a Dask scheduler address tcp://HOST:PORT (or tls://; an IPv6
    host in brackets), checked before anything starts; InputError otherwise."""
    m = _ADDRESS.match(address)
    if not m or not 1 <= int(m.group(3)) <= 65535:
        raise InputError(
            "--scheduler",
            address,
            "must be a scheduler address tcp://HOST:PORT (e.g. "
            "tcp://127.0.0.1:8786; IPv6 as tcp://[::1]:8786)",
        )
    return m.group(1), m.group(2).strip("[]"), int(m.group(3))


@dataclass
class Store:
    """The results file: its columns, the designs it holds, and an append for new rows."""

    path: Path
    columns: list[str]
    rows: dict[str, dict[str, Any]]

    @staticmethod
    def columns_of(spec: DesignSpec) -> list[str]:
        return ["id", *spec.parameters, "status", "reason", *METRICS, "seconds"]

    @classmethod
    def check(cls, path: Path, spec: DesignSpec) -> None:
        """InputError unless ``path`` (when it exists) is a results table of ``spec`` to resume."""
        if path.exists() or path.is_symlink():
            _read_rows(path, cls.columns_of(spec))

    @classmethod
    def open(cls, path: Path, spec: DesignSpec, resume: bool) -> Store:
        columns = cls.columns_of(spec)
        rows: dict[str, dict[str, Any]] = {}
        if path.exists():
            if not resume:
                raise InputError(
                    str(path), None, "exists: pass --resume to continue it, or use another --out"
                )
            rows = _read_rows(path, columns)
        else:
            path.parent.mkdir(parents=True, exist_ok=True)
            with path.open("w", encoding="utf-8", newline="") as fh:
                csv.writer(fh).writerow(columns)
                fh.flush()
                os.fsync(fh.fileno())
        return cls(path, columns, rows)

    def append(self, row: dict[str, Any]) -> None:
        """Write one design's row (once), flushed to disk before returning."""
        if row["id"] in self.rows:
            return
        with self.path.open("a", encoding="utf-8", newline="") as fh:
            csv.writer(fh).writerow([_cell(row.get(c, "")) for c in self.columns])
            fh.flush()
            os.fsync(fh.fileno())
        self.rows[row["id"]] = row


def _cell(value: Any) -> str:
    return repr(value) if isinstance(value, float) else str(value)


def _read_rows(path: Path, columns: list[str]) -> dict[str, dict[str, Any]]:
    """The complete rows of an earlier run; a row cut short by a kill is dropped (and cut).
    InputError for a file that is not a results table (not regular, not UTF-8, a NUL)."""
    st = path.stat()
    if not stat.S_ISREG(st.st_mode):
        raise InputError(str(path), None, "is not a regular file (a FIFO or device?)")
    data = path.read_bytes()
    try:
        data.decode("utf-8")
    except UnicodeDecodeError:
        raise InputError(str(path), None, "is not UTF-8 text: not a results table") from None
    if b"\0" in data:
        raise InputError(str(path), None, "holds a NUL byte: not a results table")
    end = data.rfind(b"\n") + 1
    if end < len(data):  # an interrupted last line
        with path.open("r+b") as fh:
            fh.truncate(end)
    try:
        return _parse_rows(path, columns)
    except csv.Error as exc:
        raise InputError(str(path), None, f"is not a results table ({exc})") from exc


def _parse_rows(path: Path, columns: list[str]) -> dict[str, dict[str, Any]]:
    with path.open(encoding="utf-8", newline="") as fh:
        reader = csv.DictReader(fh)
        if reader.fieldnames != columns:
            raise InputError(
                str(path),
                reader.fieldnames,
                f"has other columns than this spec's ({', '.join(columns)})",
            )
        rows = {}
        for raw in reader:
            row: dict[str, Any] = {}
            for key, text in raw.items():
                try:
                    row[key] = (
                        float(text)
                        if key not in ("id", "status", "reason") and text != ""
                        else text
                    )
                except ValueError:
                    row[key] = text
            rows[str(raw["id"])] = row
    return rows


def candidate_designs(spec: DesignSpec) -> list[dict[str, float]]:
    """The designs of a grid or Latin-hypercube sweep, the base head's own values first."""
    names = list(spec.parameters)
    lo = np.array([spec.parameters[n][0] for n in names])
    hi = np.array([spec.parameters[n][1] for n in names])
    if spec.method == "grid":
        axes = [np.linspace(a, b, spec.points) for a, b in zip(lo, hi, strict=True)]
        points = np.array(list(itertools.product(*axes)))
    else:
        from scipy.stats import qmc  # type: ignore[import-untyped]

        unit = qmc.LatinHypercube(d=len(names), seed=spec.seed).random(spec.n)
        points = lo + unit * (hi - lo)
    return [dict(zip(names, map(float, p), strict=True)) for p in points]


def base_values(spec: DesignSpec) -> dict[str, float]:
    """The base head's own values of the swept parameters (the reference design)."""
    import math

    out = {}
    for name in spec.parameters:
        if name.startswith("limits."):
            field = name.split(".", 1)[1]
            value = getattr(spec.base.limits, field.removesuffix("_deg"))
            out[name] = math.degrees(value) if field.endswith("_deg") else float(value)
        else:
            out[name] = float(getattr(spec.base, name))
    return out


class WarmPlugin(WorkerPlugin):
    """Compile (or load from numba's cache) the kernels once per worker, at its start, so that
    no design pays for it; a worker the nanny restarts runs it again."""

    name = "powerhead-warm"

    def setup(self, worker: Any) -> None:
        warm()


@dataclass
class Engine:
    """A Dask client and the cluster it may own; ``close`` stops what it started."""

    client: Any
    cluster: Any
    scratch: Scratch | None = None

    @classmethod
    def start(cls, scheduler: str | None, workers: int | None) -> Engine:
        """Connect to ``scheduler``, or start a local cluster of ``workers`` processes whose
        scratch folder goes with it however this process ends (:class:`~powerhead.app.files.reaper.Scratch`)."""
        import dask
        from distributed import Client, LocalCluster

        if scheduler is not None:
            _probe(scheduler)
            try:
                client = Client(scheduler, timeout=CONNECT_SECONDS)
            except (OSError, ValueError) as exc:
                raise InputError("--scheduler", scheduler, f"cannot be reached ({exc})") from exc
            engine = cls(client, None)
        else:
            n = workers or os.cpu_count() or 1
            engine = cls(None, None, Scratch("powerhead-dask-"))
            try:
                # The scheduler's folder too (it reads the config, not local_directory).
                dask.config.set({"temporary-directory": str(engine.scratch.path)})  # type: ignore[union-attr]
                engine.cluster = LocalCluster(
                    n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
                    dashboard_address="127.0.0.1:0", silence_logs=50,
                    local_directory=str(engine.scratch.path),  # type: ignore[union-attr]
                )  # fmt: skip
                engine.client = Client(engine.cluster)
            except BaseException:
                engine.close()
                raise
        engine.client.register_plugin(WarmPlugin())
        return engine

    @property
    def dashboard(self) -> str | None:
        link = getattr(self.client, "dashboard_link", None)
        return str(link) if link else None

    def close(self) -> None:
        """Stop the client, then the cluster and its scratch folder if this engine made them."""
        try:
            if self.client is not None:
                self.client.close()
            if self.cluster is not None:
                self.cluster.close()
        finally:
            if self.scratch is not None:
                self.scratch.close()

    def evaluate(
        self, settings: dict[str, Any], designs: list[dict[str, float]], store: Store,
        progress: Callable[[int], None] | None = None,
    ) -> list[dict[str, Any]]:  # fmt: skip
        """Rows of ``designs`` (from the store where it has them), new ones stored as they come."""
        from distributed import as_completed

        todo, seen = [], set()
        for d in designs:
            ident = design_id(d)
            if ident not in store.rows and ident not in seen:
                todo.append(d)
                seen.add(ident)
        done = len(designs) - len(todo)
        if progress is not None and done:
            progress(done)
        futures = [
            self.client.submit(
                evaluate_design, settings, d, key=f"design-{design_id(d)}", pure=False, retries=2
            )
            for d in todo
        ]
        for future in as_completed(futures):
            store.append(future.result())
            if progress is not None:
                progress(1)
        return [store.rows[design_id(d)] for d in designs]


def _objective_matrix(
    spec: DesignSpec, rows: list[dict[str, Any]]
) -> tuple[np.ndarray, np.ndarray]:
    """(F to minimise (N, k), G <= 0 constraints (N, c)); failed designs get +inf."""
    f = np.full((len(rows), len(spec.objectives)), np.inf)
    g = np.zeros((len(rows), 2 * len(spec.constraints)))
    for i, row in enumerate(rows):
        if row.get("status") != "ok":
            g[i] = 1.0
            continue
        for j, name in enumerate(spec.objectives):
            value = float(row.get(name, np.nan))
            if np.isfinite(value):
                f[i, j] = -value if name in spec.maximize else value
        for j, (name, (lo, hi)) in enumerate(spec.constraints.items()):
            value = float(row.get(name, np.nan))
            g[i, 2 * j] = lo - value if np.isfinite(value) else 1.0
            g[i, 2 * j + 1] = value - hi if np.isfinite(value) else 1.0
    return f, g


def run_sweep(
    spec: DesignSpec, out: Path, engine: Engine, resume: bool = False,
    progress: Callable[[int], None] | None = None,
) -> list[dict[str, Any]]:  # fmt: skip
    """Every design's row (the base head's first), stored in ``out``/results.csv as it arrives."""
    store = Store.open(out / RESULTS, spec, resume)
    settings = spec.to_dict()
    base = [base_values(spec)]
    if spec.method != "nsga2":
        return engine.evaluate(settings, base + candidate_designs(spec), store, progress)
    rows = engine.evaluate(settings, base, store, progress)
    for batch in _nsga2_batches(
        spec, lambda designs: engine.evaluate(settings, designs, store, progress)
    ):
        rows += batch
    return rows


def _nsga2_batches(
    spec: DesignSpec, evaluate: Callable[[list[dict[str, float]]], list[dict[str, Any]]]
) -> Iterator[list[dict[str, Any]]]:
    """pymoo's NSGA-II, asked for a population at a time; each population evaluated in parallel."""
    from pymoo.algorithms.moo.nsga2 import NSGA2
    from pymoo.core.problem import Problem

    names = list(spec.parameters)
    xl = np.array([spec.parameters[n][0] for n in names])
    xu = np.array([spec.parameters[n][1] for n in names])
    problem = Problem(
        n_var=len(names), n_obj=len(spec.objectives), n_ieq_constr=2 * len(spec.constraints),
        xl=xl, xu=xu,
    )  # fmt: skip
    algorithm = NSGA2(pop_size=spec.population)
    algorithm.setup(problem, termination=("n_gen", spec.generations), seed=spec.seed, verbose=False)
    while algorithm.has_next():
        pop = algorithm.ask()
        designs = [dict(zip(names, map(float, x), strict=True)) for x in pop.get("X")]
        rows = evaluate(designs)
        f, g = _objective_matrix(spec, rows)
        pop.set("F", f)
        if g.shape[1]:
            pop.set("G", g)
        algorithm.tell(infills=pop)
        yield rows


def pareto_rows(spec: DesignSpec, rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The non-dominated feasible designs (pymoo's non-dominated sorting), each once."""
    from pymoo.util.nds.non_dominated_sorting import NonDominatedSorting

    unique = list({r["id"]: r for r in rows}.values())
    f, g = _objective_matrix(spec, unique)
    ok = np.isfinite(f).all(axis=1) & (g <= 0).all(axis=1)
    idx = np.flatnonzero(ok)
    if not idx.size:
        return []
    front = NonDominatedSorting().do(f[idx], only_non_dominated_front=True)
    return [unique[i] for i in idx[front]]
