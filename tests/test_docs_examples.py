"""The README's and docs' Python examples, and the scripts in examples/, run as written."""

from __future__ import annotations

import re
import runpy
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
DOCS = [ROOT / "README.md", ROOT / "docs" / "api.md"]


def _python_blocks() -> list[tuple[str, str, str | None]]:
    """(where, code, the ```text block right after it, or None) of every Python example."""
    out = []
    for path in DOCS:
        text = path.read_text(encoding="utf-8")
        pattern = r"```python\n(.*?)```(?:\n\n```text\n(.*?)```)?"
        for k, (block, expected) in enumerate(re.findall(pattern, text, flags=re.S)):
            out.append((f"{path.name}#{k}", block, expected or None))
    return out


@pytest.mark.parametrize(
    ("where", "block", "expected"), _python_blocks(), ids=[w for w, _, _ in _python_blocks()]
)
def test_python_block_prints_what_the_docs_show(
    where: str, block: str, expected: str | None, capsys: pytest.CaptureFixture[str]
) -> None:
    assert expected is not None, f"{where}: follow the example with its output in a ```text block"
    exec(compile(block, where, "exec"), {})
    assert capsys.readouterr().out == expected


@pytest.mark.parametrize("script", sorted((ROOT / "examples").glob("*.py")), ids=lambda p: p.name)
def test_example_script_runs(
    script: Path,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    monkeypatch.setattr(sys, "argv", [str(script), str(tmp_path)])
    runpy.run_path(str(script), run_name="__main__")
    expected = ROOT / "examples" / "expected" / f"{script.stem}.txt"
    assert capsys.readouterr().out == expected.read_text(encoding="utf-8")


def test_docs_name_only_existing_commands() -> None:
    from powerhead.app.cli import build_parser

    commands = set(build_parser()._subparsers._group_actions[0].choices)  # type: ignore[union-attr]
    for path in [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]:
        for cmd in re.findall(
            r"\.venv/bin/powerhead ([a-z][a-z-]*)", path.read_text(encoding="utf-8")
        ):
            assert cmd in commands, (path.name, cmd)
