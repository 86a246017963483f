"""Output folders: the manifest lists exactly what the run wrote, and a second run into a
folder that a run is writing is refused at once (so two runs cannot mix their files)."""

from __future__ import annotations

import fcntl
import json
import os
from pathlib import Path

import pytest
from conftest import DATA

from powerhead.app.cli import main
from powerhead.app.files.output_dir import MANIFEST, output_directory, verify
from powerhead.exceptions import InputError


def test_the_manifest_lists_what_the_run_wrote_and_nothing_it_left(tmp_path: Path) -> None:
    out = tmp_path / "out"
    out.mkdir()
    (out / "notes.txt").write_text("the user's own file")
    (out / "program.html").write_text("a stale animation of an earlier run")
    with output_directory(out) as folder:
        (folder / "summary.json").write_text("{}")
        (folder / "program.html").write_text("this run's animation")
    listed = json.loads((out / MANIFEST).read_text())["files"]
    assert sorted(listed) == ["program.html", "summary.json"]
    assert verify(out)
    (out / "summary.json").write_text('{"changed": 1}')
    assert not verify(out)


def test_an_export_into_a_folder_with_other_files_lists_only_its_own(tmp_path: Path) -> None:
    out = tmp_path / "lc"
    out.mkdir()
    (out / "old-notes.md").write_text("x")
    assert main(["export-linuxcnc", "--out", str(out)]) == 0
    listed = json.loads((out / MANIFEST).read_text())["files"]
    assert "old-notes.md" not in listed and "powerhead.ini" in listed
    assert verify(out)


def test_a_second_run_into_a_folder_being_written_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "nc"
    out.mkdir()
    fd = os.open(out, os.O_RDONLY | os.O_DIRECTORY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)  # another run holds it
        with pytest.raises(InputError, match="another powerhead run"), output_directory(out):
            pass
        assert main(["nc", str(DATA / "nc" / "helix.ngc"), "--out", str(out)]) == 2
        assert "another powerhead run" in capsys.readouterr().err
        assert not (out / MANIFEST).exists() and not (out / "summary.json").exists()
    finally:
        os.close(fd)
    assert main(["nc", str(DATA / "nc" / "helix.ngc"), "--out", str(out)]) in (0, 1)
    assert verify(out)
