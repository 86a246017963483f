"""The layers of docs/architecture.md, enforced by reading every import of every module.

A module may import modules of its own layer or of a lower one, never of a higher one, and the
module graph (imports inside functions included) has no cycle.
"""

from __future__ import annotations

import ast
import importlib
from pathlib import Path

import pytest

import powerhead as ph

ROOT = Path(__file__).resolve().parent.parent

#: Source folder of each subpackage: the design card's top-level folders, which powerhead/<name>
#: links to (powerhead/robot -> ../robot, ...).
SOURCES = {
    "powerhead": ROOT / "powerhead",
    "powerhead.robot": ROOT / "robot",
    "powerhead.kinematics": ROOT / "kinematics",
    "powerhead.collision": ROOT / "collision",
    "powerhead.constraints": ROOT / "constraints",
    "powerhead.workspace": ROOT / "workspace",
    "powerhead.calibration": ROOT / "calibration",
    "powerhead.limits": ROOT / "limits",
}

#: The layers, lowest first: (name, module prefixes). Kept in step with docs/architecture.md.
LAYERS: list[tuple[str, tuple[str, ...]]] = [
    (
        "base",
        (
            "powerhead.exceptions",
            "powerhead.types",
            "powerhead.chunks",
            "powerhead.timing",
            "powerhead._atomic",
            "powerhead.numbers",
            "powerhead.kernels",
            "powerhead.user_cache",
            "powerhead.progress",
            "powerhead.margin_rule",
            "powerhead.margin_table",
            "powerhead.resident",
        ),
    ),
    ("robot", ("powerhead.robot",)),
    ("kinematics", ("powerhead.kinematics",)),
    ("collision", ("powerhead.collision",)),
    ("constraints", ("powerhead.constraints",)),
    ("workspace", ("powerhead.workspace",)),
    ("calibration", ("powerhead.calibration",)),
    ("checks", ("powerhead.limits.checks",)),
    ("certificate", ("powerhead.limits.certificate",)),
    ("guard", ("powerhead.limits.guard",)),
    ("paths", ("powerhead.limits.paths",)),
    ("controller", ("powerhead.limits.controller",)),
    ("stores", ("powerhead.limits.stores",)),
    ("app", ("powerhead.app", "powerhead.limits", "powerhead")),
]


def _modules() -> dict[str, Path]:
    out: dict[str, Path] = {}
    for package, folder in SOURCES.items():
        for path in folder.rglob("*.py"):
            rel = path.relative_to(folder).with_suffix("")
            parts = [p for p in rel.parts if p != "__init__"]
            out[".".join([package, *parts])] = path
    return out


MODULES = _modules()


def _layer(module: str) -> int:
    best, rank = -1, -1
    for k, (_, prefixes) in enumerate(LAYERS):
        for prefix in prefixes:
            if (module == prefix or module.startswith(prefix + ".")) and len(prefix) > best:
                best, rank = len(prefix), k
    assert rank >= 0, f"{module} belongs to no layer"
    return rank


def _imports(module: str, path: Path) -> set[str]:
    """powerhead modules imported by ``module`` anywhere in its file."""
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = [node.module] + [f"{node.module}.{a.name}" for a in node.names]
        else:
            continue
        for name in names:
            if name in MODULES and name != module:
                found.add(name)
    return found


GRAPH = {m: _imports(m, p) for m, p in MODULES.items()}


def test_subpackages_are_links_to_the_top_level_folders() -> None:
    """powerhead/robot is a link to robot/ and so on: the design card's folders stay at the
    top, and the import path is a path on disk that any tool can follow (no mapping)."""
    pyproject = (ROOT / "pyproject.toml").read_text(encoding="utf-8")
    assert "package-dir" not in pyproject and "__path__" not in (
        ROOT / "powerhead" / "__init__.py"
    ).read_text(encoding="utf-8")
    for package, folder in SOURCES.items():
        if package == "powerhead":
            continue
        link = ROOT / "powerhead" / package.split(".", 1)[1]
        assert link.is_symlink() and link.resolve() == folder.resolve(), link


def test_every_package_is_in_the_built_distribution() -> None:
    """pyproject's package list names every package (a folder with __init__.py), so that a
    wheel, not only the editable install, holds every module."""
    import tomllib

    listed = set(
        tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["tool"]["setuptools"][
            "packages"
        ]
    )
    found = {m for m, path in MODULES.items() if path.name == "__init__.py"}
    # powerhead.data holds data files only (the shipped checks): listed, without a module.
    assert found == listed - {"powerhead.data"}, (sorted(found - listed), sorted(listed - found))


@pytest.mark.parametrize("module", sorted(MODULES))
def test_every_module_is_where_its_name_says(module: str) -> None:
    """The file a module's dotted name names in the checkout (powerhead/limits/paths/nc_program.py
    for powerhead.limits.paths.nc_program), as mypy and pyright resolve it, is the one Python
    imports: the installed package is the checkout itself."""
    import importlib.util

    parts = module.split(".")
    as_path = ROOT.joinpath(*parts)
    on_disk = as_path / "__init__.py" if as_path.is_dir() else as_path.with_suffix(".py")
    spec = importlib.util.find_spec(module)
    assert spec is not None and spec.origin is not None
    assert Path(spec.origin).resolve() == on_disk.resolve() == MODULES[module].resolve()


def test_every_module_has_a_layer_and_the_layers_are_documented() -> None:
    doc = (ROOT / "docs" / "architecture.md").read_text(encoding="utf-8")
    for name, prefixes in LAYERS:
        assert f"**{name}**" in doc, name
        for prefix in prefixes:
            assert f"`{prefix}`" in doc, prefix
    assert len(MODULES) > 50
    for module in MODULES:
        _layer(module)


@pytest.mark.parametrize("module", sorted(MODULES))
def test_imports_point_down(module: str) -> None:
    mine = _layer(module)
    up = sorted(m for m in GRAPH[module] if _layer(m) > mine)
    assert not up, f"{module} ({LAYERS[mine][0]}) imports a higher layer: {up}"


def test_no_import_cycles() -> None:
    # The facade (powerhead/__init__) imports everything for type checkers only; a module
    # importing a name from it (the version) is no cycle through the layers.
    graph = {m: {d for d in deps if d != "powerhead"} for m, deps in GRAPH.items()}
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(m: str) -> None:
        state[m] = 1
        stack.append(m)
        for d in sorted(graph[m]):
            if state.get(d) == 1:
                cycle = [*stack[stack.index(d) :], d]
                raise AssertionError("import cycle: " + " -> ".join(cycle))
            if d not in state:
                visit(d)
        stack.pop()
        state[m] = 2

    for m in sorted(graph):
        if m not in state:
            visit(m)


def test_the_rule_catches_a_back_edge(tmp_path: Path) -> None:
    # The reader sees an import inside a function as well as at the top.
    bad = tmp_path / "bad.py"
    bad.write_text("def f():\n    from powerhead.app.reports.report import build_report\n")
    assert _imports("powerhead.robot.bad", bad) == {"powerhead.app.reports.report"}
    assert _layer("powerhead.app.reports.report") > _layer("powerhead.robot.head")


def test_public_api_names_exist() -> None:
    assert sorted(set(ph.__all__)) == sorted(ph.__all__)
    for name in ph.__all__:
        assert getattr(ph, name) is not None, name
    assert not hasattr(ph, "no_such_name")


def test_the_public_api_is_one_list() -> None:
    """The facade names the public API once, as the imports under TYPE_CHECKING that type
    checkers read; no other list of names is written (the lazy loader and ``__all__`` read those
    imports), and each name loads as the object its import names."""
    import powerhead

    tree = ast.parse(Path(str(powerhead.__file__)).read_text(encoding="utf-8"))
    typed: dict[str, tuple[str, str]] = {}
    for node in tree.body:
        if isinstance(node, ast.If) and getattr(node.test, "id", "") == "TYPE_CHECKING":
            for imp in node.body:
                assert isinstance(imp, ast.ImportFrom) and imp.module
                for alias in imp.names:
                    typed[alias.asname or alias.name] = (imp.module, alias.name)
        assert not (isinstance(node, ast.Assign | ast.AnnAssign) and isinstance(
            node.value, ast.Dict | ast.List | ast.Tuple | ast.Set
        )), f"a second list of names at line {node.lineno}"  # fmt: skip
    assert len(typed) > 60
    assert sorted(powerhead.__all__) == sorted([*typed, "__version__"])
    for name, (module, attr) in typed.items():
        assert getattr(importlib.import_module(module), attr) is getattr(powerhead, name), name


def test_every_error_says_who_must_act(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """Each error class of powerhead.exceptions is of one kind (the input, the machine's set-up,
    or powerhead), and the CLI gives each kind its own exit status and one line."""
    import argparse

    from powerhead import exceptions as ex
    from powerhead.app import cli

    kinds = {ex.UserInputError: "input", ex.SetupError: "setup", ex.InternalError: "powerhead"}
    errors = [
        v for v in vars(ex).values()
        if isinstance(v, type) and issubclass(v, ex.PowerheadError) and v not in kinds
        and v is not ex.PowerheadError
    ]  # fmt: skip
    assert len(errors) >= 11
    for error in errors:
        mine = [kind for kind in kinds if issubclass(error, kind)]
        assert mine, f"{error.__name__} is of no kind"
        assert error.acts in {kinds[k] for k in mine}, error.__name__
    assert ex.ProofStopped.acts == "setup" and ex.CertificationError.acts == "input"
    assert ex.CoreSubsetError.acts == "powerhead" and ex.ToolMissingError.acts == "setup"
    for error, status in (
        (ex.InputError("q1", 2.0, "must be within the stroke"), 2),
        (ex.ToolTimeoutError("rs274", 120.0), 4),
        (ex.PlannerError("no time parametrisation"), 70),
    ):

        def raising(args: argparse.Namespace, error: Exception = error) -> int:
            raise error

        monkeypatch.setattr(cli, "build_parser", lambda only: _Raising(raising))
        assert cli.main(["fk"]) == status
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and str(error) in err[0], err


class _Raising:
    """A parser whose command raises (for the CLI's mapping of errors to exit statuses)."""

    def __init__(self, func: object) -> None:
        self.func = func

    def parse_args(self, argv: list[str]) -> object:
        import argparse

        return argparse.Namespace(func=self.func)


def test_the_application_is_in_rooms() -> None:
    """powerhead/app/ has no module of its own: each is in a room that docs/architecture.md
    names and describes."""
    doc = (ROOT / "docs" / "architecture.md").read_text(encoding="utf-8")
    app = ROOT / "powerhead" / "app"
    assert sorted(p.name for p in app.glob("*.py")) == ["__init__.py"]
    rooms = sorted(p.name for p in app.iterdir() if p.is_dir() and p.name != "__pycache__")
    assert len(rooms) >= 7
    for room in rooms:
        assert f"| `powerhead.app.{room}` |" in doc, room
        assert (app / room / "__init__.py").is_file(), room
    # Making a check is below the application: every caller (the CLI, the facade, a script)
    # makes it the same way, and the application owns no stored state.
    assert _layer("powerhead.limits.stores.check_store") < _layer("powerhead.app.cli")
    assert not (app / "stores").exists()


def test_every_margin_declares_its_unit() -> None:
    """Each table of margins declares its rows' units beside their names; the lookup reads
    those declarations and refuses a name none declares (no unit is guessed from a name)."""
    from powerhead.constraints.margins import MARGIN_NAMES, MARGIN_UNITS
    from powerhead.exceptions import InternalError
    from powerhead.limits.checks.box import BOX_NAMES, BOX_UNITS
    from powerhead.limits.checks.check import margin_unit
    from powerhead.limits.paths.nc_program import MACHINE_NAMES, MACHINE_UNITS, NC_NAMES, unit_of

    assert list(MARGIN_UNITS) == list(MARGIN_NAMES) and list(BOX_UNITS) == list(BOX_NAMES)
    assert list(MACHINE_UNITS) == list(MACHINE_NAMES)
    assert [margin_unit(n) for n in ("q1_min", "theta2_max", "alpha3", "delta1", "z_tool")] == [
        "m", "rad", "rad", "m", "m",
    ]  # fmt: skip
    assert margin_unit("box_theta_max") == "rad" and unit_of("q2_speed") == "m/s"
    assert {unit_of(n) for n in NC_NAMES} == {"m", "rad", "m/s", "m/s2"}
    for name in ("theta_fake", "q1_speed_max", ""):
        with pytest.raises(InternalError, match="no declared unit"):
            margin_unit(name)
    source = (ROOT / "limits" / "checks" / "check.py").read_text(encoding="utf-8")
    assert 'startswith(("theta"' not in source


def test_no_private_name_is_imported_across_modules() -> None:
    """A kernel's table offsets and helpers that another module uses are public names of the
    module that owns the table (PG_A, WK_Q, GO_STATE...): no module imports another's
    underscore names."""
    found = []
    for module, path in MODULES.items():
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("powerhead"):
                private = [a.name for a in node.names if a.name.startswith("_")]
                private = [n for n in private if not n.startswith("__")]
                if private:
                    found.append((module, node.module, private))
    assert not found, found


def test_kernel_tables_are_laid_out_once() -> None:
    """Each kernel table's offsets are one set of named constants in the module that owns it,
    distinct and inside the table's declared size."""
    from powerhead.kinematics import fk_kernel as fk
    from powerhead.limits.guard import guard_kernel as gk

    tables = {
        "PG_": (fk, fk.N_GEOMETRY),
        "WK_": (fk, fk.N_WORK),
        "XS_": (fk, fk.N_FK),
        "GO_": (gk, gk.N_GUARD_OUT),
        "G_": (gk, gk.N_GUARD_PARAMS),
    }
    for prefix, (module, size) in tables.items():
        offsets = {k: v for k, v in vars(module).items() if k.startswith(prefix) and k.isupper()}
        assert offsets, prefix
        values = list(offsets.values())
        assert all(isinstance(v, int) and 0 <= v < size for v in values), (prefix, offsets)
        assert len(set(values)) == len(values), (prefix, offsets)


#: Each shared rule: the module that writes it, and patterns of its arithmetic or its tests that
#: no other module may write (each found once in the owner).
SHARED_RULES: dict[str, tuple[str, tuple[str, ...]]] = {
    "smallest margin": (
        "powerhead.margin_rule",
        (r"if not \(m\[j\] == m\[j\]\):", r"if m\[j\] < m\[best\]:"),
    ),
    "leg vector": (
        "powerhead.kinematics.leg_formula",
        (
            r"0\.5 \* \(u \* u - v \* v\) \+ v \* \(u \* rx \+ v \* ry\)",
            r"u \* \(v \+ \(u \* rx \+ v \* ry\)\)",
            r"a \* \(k \* t \+ c \* r\) - b \* r",
            r"z \+ a \* \(u \* ry - v \* rx\)",
        ),
    ),
    "guard's order of tests": (
        "powerhead.limits.guard.guard_kernel",
        (
            r"if dt < 0\.0:",
            r"if dt == 0\.0:",
            r"\* dt \+ 1e-9",
            r"return R_OUTSIDE",
            r"return R_BRAKING",
            r"return R_WARN",
        ),
    ),
}


def test_each_shared_rule_is_written_once() -> None:
    """The smallest margin, the leg vector and the guard's order of tests are each written in
    one module (the rest call it): their patterns occur once there and nowhere else; and no
    other module defines a function of its own for the smallest margin."""
    import re

    for rule, (owner, patterns) in SHARED_RULES.items():
        for pattern in patterns:
            where = {
                module: len(re.findall(pattern, path.read_text(encoding="utf-8")))
                for module, path in MODULES.items()
            }
            found = {m: n for m, n in where.items() if n}
            assert found == {owner: 1}, (rule, pattern, found)
    for module, path in MODULES.items():
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            if isinstance(node, ast.FunctionDef) and "smallest" in node.name:
                if module == "powerhead.margin_rule":
                    continue
                # Only a wrapper that calls the rule: CheckResult.smallest, MarginTable.smallest.
                calls = {
                    n.func.id
                    for n in ast.walk(node)
                    if isinstance(n, ast.Call) and isinstance(n.func, ast.Name)
                }
                assert calls & {"smallest_item", "smallest_rows"}, (module, node.name)


def test_the_rule_check_catches_a_second_copy() -> None:
    """The pattern check sees a copy of the leg formula or of the NaN rule (so it can fail)."""
    import re

    copy = "ly = a * (k * (0.5 * (u * u - v * v) + v * (u * rx + v * ry)) + c * ry) - b * ry"
    assert re.findall(SHARED_RULES["leg vector"][1][0], copy)
    nan_rule = "        if not (m[j] == m[j]):\n            return j"
    assert re.findall(SHARED_RULES["smallest margin"][1][0], nan_rule)


def test_margins_of_many_samples_have_one_shape() -> None:
    """Table 1's margins, the exact check's and the paper check's come back as one type, a
    MarginTable: (R, N) values, R names, R declared units, the one smallest-margin rule."""
    import numpy as np

    from powerhead.constraints.margins import constraint_margins
    from powerhead.kinematics.inverse import leg_lengths
    from powerhead.limits.checks.exact_check import ExactCheck
    from powerhead.limits.checks.paper_check import PaperCheck
    from powerhead.margin_table import MarginTable
    from powerhead.robot.head import Head

    head = Head()
    z, th, ps = np.array([0.6, 0.7]), np.radians([10.0, 30.0]), np.radians([0.0, 40.0])
    q = leg_lengths(head, z, th, ps)
    tables = [
        constraint_margins(head, z, th, ps),
        ExactCheck(head).margins(q),
        PaperCheck.for_head(head).margins(q),
    ]
    for table in tables:
        assert isinstance(table, MarginTable)
        assert table.values.shape == (len(table.names), 2) and len(table.units) == len(table.names)
        assert set(table.units) <= {"m", "rad"}
        index, value = table.smallest()
        assert np.array_equal(value, table.values[index, [0, 1]])
