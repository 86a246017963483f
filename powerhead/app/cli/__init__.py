"""The ``powerhead`` console script: ``main(argv) -> int`` behind it, so tests call it in-process.

Exit status: 0 success; 2 the input must change, 4 the machine's set-up must (a missing program,
a time limit), 70 a defect in powerhead (one line on stderr each, no traceback); some commands
use 1 for a negative answer (outside a limit, a failed validation) and nc 3 for "not judged".
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
import traceback
from collections.abc import Sequence
from typing import NoReturn

from powerhead import __version__
from powerhead.exceptions import PowerheadError, Terminated

#: Each command's name and its module under powerhead.app.cli.commands, in the order of --help.
#: A run imports only its own command's module (the others load heavy libraries).
#: Exit status by who must act on an error (powerhead.exceptions): the input, the machine's
#: set-up, or powerhead (EX_SOFTWARE). 0, 1 and 3 are the commands' own verdicts.
EXIT_STATUS = {"input": 2, "setup": 4, "powerhead": 70}

COMMANDS = {
    "ik": "ik",
    "fk": "fk",
    "head": "head_template",
    "urdf": "urdf",
    "mjcf": "mjcf",
    "validate": "validate",
    "calibrate": "calibrate",
    "workspace": "workspace",
    "thresholds": "thresholds",
    "check": "check",
    "evaluate": "evaluate",
    "replay": "replay",
    "path": "path",
    "nc": "nc",
    "export-check": "export_check",
    "verify": "verify",
    "export-linuxcnc": "export_linuxcnc",
    "view": "view",
    "report": "report",
    "design": "design",
    "bench": "bench",
}


class UsageError(Exception):
    """An argparse usage error, reported as one line."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        raise UsageError(f"{self.prog}: {message}")


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The argument parser with every subcommand (or only the command ``only``)."""
    parser = _Parser(
        prog="powerhead",
        description="Kinematics, workspace and limit protection of the 1T2R parallel power head.",
    )
    parser.add_argument("--version", action="version", version=f"powerhead {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    for name, module in COMMANDS.items():
        if only is None or name == only:
            importlib.import_module(f"powerhead.app.cli.commands.{module}").add_parser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI with ``argv`` (default: sys.argv[1:]); returns the exit status."""
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser(argv[0] if argv and argv[0] in COMMANDS else None)
    try:
        args = parser.parse_args(argv)
        status: int = args.func(args)
    except UsageError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except PowerheadError as exc:
        if exc.acts == "powerhead":
            if os.environ.get("POWERHEAD_DEBUG"):
                traceback.print_exc()
            print(
                f"powerhead: internal error (a defect in powerhead: please report it with the "
                f"command; POWERHEAD_DEBUG=1 shows where): {exc}",
                file=sys.stderr,
            )
            return EXIT_STATUS["powerhead"]
        what = "error" if exc.acts == "input" else "set-up error"
        print(f"powerhead: {what}: {exc}", file=sys.stderr)
        return EXIT_STATUS[exc.acts]
    except BrokenPipeError:
        # The reader went away (e.g. `| head`); silence the flush at exit too.
        sys.stdout = open(os.devnull, "w")
        return 0
    except OSError as exc:
        # A file the command reads or writes failed under it (a full disk, a folder removed,
        # permissions changed): say which and why. Every write is atomic, so nothing is left
        # half-written.
        where = f" {exc.filename!r}" if exc.filename else ""
        print(f"powerhead: error: cannot use{where}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    except Terminated:
        print("powerhead: terminated", file=sys.stderr)
        return 143
    except KeyboardInterrupt:
        print("powerhead: interrupted", file=sys.stderr)
        return 130
    return status


def run() -> None:
    """Console-script entry point."""
    leave(main())


def leave(status: int) -> NoReturn:
    """End the process with ``status``. Once numba is on, the interpreter's own teardown of
    the compiled kernels takes up to half a second (0.5 s after a long ``nc --out``) and does
    nothing a user needs: so the exit handlers run (temporary folders, Dask and meshcat
    shutdowns), the output streams are flushed, and the process ends there. Every file was
    written and closed atomically before; a thread still running keeps the ordinary exit."""
    import threading

    from powerhead import kernels

    if not kernels.is_on() or any(
        not t.daemon for t in threading.enumerate() if t is not threading.main_thread()
    ):
        sys.exit(status)
    import atexit

    atexit._run_exitfuncs()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):  # a reader gone (a pipe), a stream closed
            pass
    os._exit(status)
