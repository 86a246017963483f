"""The README's and docs' Python examples, and the scripts in examples/, run as written."""

from __future__ import annotations

import re
import runpy
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
DOCS = [ROOT / "README.md", ROOT / "docs" / "api.md"]


def _python_blocks() -> list[tuple[str, str]]:
    out = []
    for path in DOCS:
        for k, block in enumerate(
            re.findall(r"```python\n(.*?)```", path.read_text(encoding="utf-8"), flags=re.S)
        ):
            out.append((f"{path.name}#{k}", block))
    return out


@pytest.mark.parametrize(("where", "block"), _python_blocks(), ids=[w for w, _ in _python_blocks()])
def test_python_block_runs(where: str, block: str, capsys: pytest.CaptureFixture[str]) -> None:
    exec(compile(block, where, "exec"), {})
    assert capsys.readouterr().out.strip()


@pytest.mark.parametrize("script", sorted((ROOT / "examples").glob("*.py")), ids=lambda p: p.name)
def test_example_script_runs(
    script: Path,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    monkeypatch.setattr(sys, "argv", [str(script), str(tmp_path)])
    runpy.run_path(str(script), run_name="__main__")
    assert capsys.readouterr().out.strip()


def test_docs_name_only_existing_commands() -> None:
    from powerhead.cli import build_parser

    commands = set(build_parser()._subparsers._group_actions[0].choices)  # type: ignore[union-attr]
    for path in [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]:
        for cmd in re.findall(
            r"\.venv/bin/powerhead ([a-z][a-z-]*)", path.read_text(encoding="utf-8")
        ):
            assert cmd in commands, (path.name, cmd)
