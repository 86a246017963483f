"""Re-derive and prove the paper's head's shipped certified checks after a deliberate change to
the fit, the proof or the check: ``python tests/regenerate_shipped.py`` (a few minutes on 2
cores; ``python tests/regenerate_shipped.py paper_box`` for one of them); review the diff of
powerhead/data before committing."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from powerhead.limits.certificate.proof import derive_certified_check
from powerhead.limits.checks.box import PAPER_BOX, OperatingBox
from powerhead.limits.stores.check_store import SHIPPED, stored_form
from powerhead.robot.head import Head

DATA = Path(__file__).resolve().parents[1] / "powerhead" / "data"


def main() -> None:
    only = set(sys.argv[1:])
    for name, box in (("whole", OperatingBox()), ("paper_box", PAPER_BOX)):
        if only and name not in only:
            continue
        check = derive_certified_check(Head(), box, progress=lambda f, m: print(f"  {m}", end="\r"))
        (DATA / SHIPPED[name]).write_text(
            json.dumps(stored_form(check, Head(), box), indent=1) + "\n"
        )
        seconds = check.certificate["seconds"]
        print(f"wrote powerhead/data/{SHIPPED[name]} ({seconds:.0f} s, {check.layout()})")


if __name__ == "__main__":
    main()
