"""Rewrite the Structured Text golden files of tests/data after a deliberate change to the
generated code: ``python tests/regenerate_golden.py``; review the diff before committing."""

from __future__ import annotations

import math
from pathlib import Path

from powerhead.limits.checks.box import PAPER_BOX, OperatingBox
from powerhead.limits.checks.paper_check import PaperCheck
from powerhead.limits.controller.core_files import certified_check_st, core_st, paper_check_st
from powerhead.limits.stores.check_store import certified_check_for
from powerhead.robot.head import Head

DATA = Path(__file__).parent / "data"
#: The box of the second core golden file.
GOLDEN_BOX = OperatingBox(0.6, 0.8, math.radians(35.0))


def main() -> None:
    head = Head()
    files = {
        "golden_core_paper.st": core_st(head),
        "golden_core_box.st": core_st(head, GOLDEN_BOX),
        "golden_certified_paper.st": certified_check_st(certified_check_for(head, PAPER_BOX)),
        "golden_paper.st": paper_check_st(PaperCheck.for_head(head)),
    }
    for name, text in files.items():
        (DATA / name).write_text(text)
        print(f"wrote tests/data/{name}")


if __name__ == "__main__":
    main()
