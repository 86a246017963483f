"""The design-sweep specification (``powerhead design SPEC.toml``), validated like a head file.

::

    [base]
    head = "my_head.toml"          # optional: the paper's head by default (relative to the spec)

    [parameters]                   # any geometry or limit field of the head file, [low, high]
    a = [0.22, 0.30]               # m
    e = [0.40, 0.55]
    "limits.q_max" = [0.85, 1.00]
    "limits.theta_i_max_deg" = [2.0, 6.0]

    [sampling]
    method = "lhs"                 # "grid" (points per parameter), "lhs" (n), "nsga2"
    n = 20                         # lhs: designs; grid: points = 3; nsga2: population, generations
    seed = 0

    [objectives]                   # the metrics to optimise, and which way
    maximize = ["dexterous_volume_l", "dexterous_theta_max_deg"]
    minimize = ["paper_false_accept_rate"]

    [constraints]                  # optional bounds on metrics: {min = x} and/or {max = y}
    min_delta_margin_mm = { min = 0.0 }

    [metrics]
    z_range = [0.62, 0.75]         # z_platform range of dexterous_theta_max_deg, m
    resolution = "coarse"          # workspace resolution
    samples = 20000                # random poses for the rates and the margins
    certified = false              # also derive and prove each design's certified check (slow)

Every error names the key and what would be valid, in one line.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from powerhead.exceptions import InputError, shown
from powerhead.numbers import finite_value
from powerhead.robot import head_file
from powerhead.robot.head import Head
from powerhead.workspace.boundary_search import RESOLUTIONS

#: The metrics a design gets (see powerhead.app.design.metrics), with their units.
METRICS = {
    "reachable_volume_l": "reachable tool-point volume, L",
    "dexterous_volume_l": "dexterous tool-point volume (every ψ), L",
    "dexterous_theta_max_deg": "dexterous θ_max guaranteed over the z range, deg",
    "min_delta_margin_mm": "smallest spindle-leg clearance beyond δ_min over feasible poses, mm",
    "jacobian_condition": "largest condition number of dq/d(z, a·u, a·v) over the dexterous workspace",
    "paper_false_accept_rate": "share of random poses the paper's check accepts but break a limit",
    "certified_false_reject_rate": "share of feasible poses the certified check rejects",
}
#: Parameters: the head file's geometry and limit keys (lengths in m, angles in degrees).
PARAMETERS = (
    "a", "b", "e", "l",
    "limits.q_min", "limits.q_max", "limits.delta_min", "limits.z_tool_max",
    "limits.theta_i_min_deg", "limits.theta_i_max_deg", "limits.alpha_max_deg",
    "limits.beta_max_deg",
)  # fmt: skip
METHODS = ("grid", "lhs", "nsga2")
#: The largest number of designs one spec may ask for.
MAX_DESIGNS = 100_000


@dataclass(frozen=True)
class DesignSpec:
    """A validated sweep: the base head, parameter ranges, sampling, objectives, metrics."""

    base: Head
    parameters: dict[str, tuple[float, float]]
    method: str
    n: int
    points: int
    population: int
    generations: int
    seed: int
    maximize: tuple[str, ...]
    minimize: tuple[str, ...]
    constraints: dict[str, tuple[float, float]] = field(default_factory=dict)
    z_range: tuple[float, float] = (0.62, 0.75)
    resolution: str = "coarse"
    samples: int = 20_000
    certified: bool = False

    @property
    def objectives(self) -> tuple[str, ...]:
        return (*self.maximize, *self.minimize)

    @property
    def n_designs(self) -> int:
        if self.method == "grid":
            return self.points ** len(self.parameters)
        if self.method == "lhs":
            return self.n
        return self.population * self.generations

    def to_dict(self) -> dict[str, Any]:
        """A plain form for the workers (the base head as its TOML text)."""
        return {
            "base_toml": head_file.dumps(self.base),
            "z_range": list(self.z_range),
            "resolution": self.resolution,
            "samples": self.samples,
            "certified": self.certified,
        }


def _table(doc: dict[str, Any], name: str, required: bool = True) -> dict[str, Any]:
    if name not in doc:
        if required:
            raise InputError(f"[{name}]", None, "missing table")
        return {}
    value = doc.pop(name)
    if not isinstance(value, dict):
        raise InputError(name, value, f"must be a table [{name}]")
    return dict(value)


def _number(key: str, value: object, low: float = -math.inf, high: float = math.inf) -> float:
    out = finite_value(value)
    if out is None:
        raise InputError(key, shown(value), "must be a finite number")
    if not low <= out <= high:
        raise InputError(key, value, f"must lie in [{low:g}, {high:g}]")
    return out


def _integer(key: str, value: object, low: int, high: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
        raise InputError(key, value, f"must be a whole number in [{low}, {high}]")
    return int(value)


def _pair(key: str, value: object) -> tuple[float, float]:
    if not isinstance(value, list) or len(value) != 2:
        raise InputError(key, value, "must be a range [low, high]")
    lo, hi = (_number(key, v) for v in value)
    if not lo < hi:
        raise InputError(key, value, "must have low < high")
    return lo, hi


def _reject_unknown(table: dict[str, Any], section: str, known: tuple[str, ...]) -> None:
    for key in table:
        raise InputError(f"{section}.{key}", table[key], f"unknown key (known: {', '.join(known)})")


def _metric_list(key: str, value: object) -> tuple[str, ...]:
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        raise InputError(key, value, "must be a list of metric names")
    for v in value:
        if v not in METRICS:
            raise InputError(key, v, f"is not a metric (known: {', '.join(METRICS)})")
    return tuple(value)


def load_spec(path: str | Path) -> DesignSpec:
    """Read and validate a spec file; InputError (one line) on any defect."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise InputError(str(path), None, f"cannot be read ({exc.strerror})") from exc
    except UnicodeDecodeError as exc:
        raise InputError(str(path), None, "is not UTF-8 text") from exc
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(str(path), None, f"is not valid TOML ({exc})") from exc
    except RecursionError as exc:
        raise InputError(str(path), None, "nests arrays or tables too deeply") from exc
    return spec_from_mapping(doc, path.parent)


def spec_from_mapping(doc: dict[str, Any], root: Path = Path(".")) -> DesignSpec:
    """A DesignSpec from a parsed TOML document (paths relative to ``root``)."""
    doc = dict(doc)
    base_t = _table(doc, "base", required=False)
    params_t = _table(doc, "parameters")
    sampling = _table(doc, "sampling")
    objectives = _table(doc, "objectives")
    constraints_t = _table(doc, "constraints", required=False)
    metrics_t = _table(doc, "metrics", required=False)
    _reject_unknown(
        doc, "spec", ("base", "parameters", "sampling", "objectives", "constraints", "metrics")
    )

    base = Head()
    if "head" in base_t:
        name = base_t.pop("head")
        if not isinstance(name, str):
            raise InputError("base.head", name, "must be a path to a head TOML file")
        base = head_file.load(root / name)
    _reject_unknown(base_t, "base", ("head",))

    if not params_t:
        raise InputError("[parameters]", None, "give at least one parameter range")
    parameters = {}
    for key, value in params_t.items():
        if key not in PARAMETERS:
            raise InputError(
                f"parameters.{key}", value, f"is not a parameter (known: {', '.join(PARAMETERS)})"
            )
        parameters[key] = _pair(f"parameters.{key}", value)

    method = sampling.pop("method", "lhs")
    if method not in METHODS:
        raise InputError("sampling.method", method, f"must be one of {', '.join(METHODS)}")
    n = _integer("sampling.n", sampling.pop("n", 20), 1, MAX_DESIGNS)
    points = _integer("sampling.points", sampling.pop("points", 3), 2, 50)
    population = _integer("sampling.population", sampling.pop("population", 12), 4, 10_000)
    generations = _integer("sampling.generations", sampling.pop("generations", 5), 1, 10_000)
    seed = _integer("sampling.seed", sampling.pop("seed", 0), 0, 2**32 - 1)
    _reject_unknown(
        sampling, "sampling", ("method", "n", "points", "population", "generations", "seed")
    )

    maximize = _metric_list("objectives.maximize", objectives.pop("maximize", []))
    minimize = _metric_list("objectives.minimize", objectives.pop("minimize", []))
    _reject_unknown(objectives, "objectives", ("maximize", "minimize"))
    if not maximize and not minimize:
        raise InputError("[objectives]", None, "give at least one metric to maximize or minimize")
    if set(maximize) & set(minimize):
        raise InputError(
            "objectives", sorted(set(maximize) & set(minimize)), "is both maximized and minimized"
        )

    constraints = {}
    for key, value in constraints_t.items():
        if key not in METRICS:
            raise InputError(
                f"constraints.{key}", value, f"is not a metric (known: {', '.join(METRICS)})"
            )
        if not isinstance(value, dict) or not value or set(value) - {"min", "max"}:
            raise InputError(
                f"constraints.{key}", value, "must be a table {min = x} and/or {max = y}"
            )
        lo = (
            _number(f"constraints.{key}.min", value.get("min", -math.inf))
            if "min" in value
            else -math.inf
        )
        hi = (
            _number(f"constraints.{key}.max", value.get("max", math.inf))
            if "max" in value
            else math.inf
        )
        if not lo <= hi:
            raise InputError(f"constraints.{key}", value, "must have min <= max")
        constraints[key] = (lo, hi)

    z_range = _pair("metrics.z_range", metrics_t.pop("z_range", [0.62, 0.75]))
    if not z_range[0] > 0:
        raise InputError("metrics.z_range", list(z_range), "must lie above the base (z > 0 m)")
    resolution = metrics_t.pop("resolution", "coarse")
    if resolution not in RESOLUTIONS:
        raise InputError(
            "metrics.resolution", resolution, f"must be one of {', '.join(RESOLUTIONS)}"
        )
    samples = _integer("metrics.samples", metrics_t.pop("samples", 20_000), 1_000, 2_000_000)
    certified = metrics_t.pop("certified", False)
    if not isinstance(certified, bool):
        raise InputError("metrics.certified", certified, "must be true or false")
    _reject_unknown(metrics_t, "metrics", ("z_range", "resolution", "samples", "certified"))
    needs_certified = "certified_false_reject_rate" in (*maximize, *minimize, *constraints)
    if needs_certified and not certified:
        raise InputError(
            "metrics.certified", False, "must be true to use certified_false_reject_rate"
        )

    spec = DesignSpec(
        base, parameters, method, n, points, population, generations, seed, maximize,
        minimize, constraints, z_range, resolution, samples, certified,
    )  # fmt: skip
    if spec.n_designs > MAX_DESIGNS:
        raise InputError("sampling", spec.n_designs, f"asks for over {MAX_DESIGNS} designs")
    return spec
