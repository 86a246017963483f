"""LinuxCNC's RS274/NGC interpreter (``rs274``, Debian's ``linuxcnc-uspace``) as a subprocess.

powerhead numbers every block of the program with ``N<line>`` so that each canonical call the
interpreter prints names its source line, writes a tool table and an empty parameter file, runs
``rs274 -t tool.tbl -v params.var -g program.ngc`` and returns the canonical calls. This is the
only module that knows the interpreter; another dialect needs only another adapter that yields
:class:`~powerhead.limits.paths.canonical.CanonicalCall` values.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path

import numpy as np

from powerhead.app.external.rs274_buffering import buffering_library
from powerhead.app.external.rs274_home import private_home
from powerhead.app.external.rs274_scan import MAX_BLOCK_DIGITS, MOTION_NAMES, OTHER, scan
from powerhead.exceptions import InputError, ToolMissingError, ToolTimeoutError
from powerhead.limits.paths.canonical import CanonicalCalls

#: How to get the interpreter on Debian.
INSTALL_HINT = (
    "LinuxCNC's G-code interpreter rs274 is not installed: run "
    "`sudo apt-get install --no-install-recommends linuxcnc-uspace`"
)
#: The longest a program may take to interpret, s.
TIMEOUT = 120.0
#: The largest program powerhead reads, bytes.
MAX_PROGRAM_BYTES = 64 * 1024 * 1024

#: A call line of the interpreter's output (one line each: no pattern crosses a newline).
_CALLS = re.compile(r"^[ \t]*(?:\d+)[ \t]+N(\S+)[ \t]+([A-Z_0-9]+)\((.*)\)[ \t]*$", re.MULTILINE)
_BLOCK_NUMBER = re.compile(r"^(\s*/?\s*)[Nn]\s*\d+\s*", re.ASCII)
#: A subroutine call (``o<name> call``, ``o100 call``): the interpreter prints no block number
#: for what the subroutine does, so a comment line numbered with the call's line goes first.
_O_CALL = re.compile(r"^\s*[oO]\s*(<[^>]*>|\d+)\s*call\b", re.ASCII)
_MARKER = "(powerhead: the line below)"
#: The longest line the interpreter reads (LinuxCNC's LINELEN 255, less its newline and end).
MAX_LINE = 252


def _die_with_parent(parent: int) -> Callable[[], None]:
    """For the child, between fork and exec: Linux sends it SIGKILL when this process dies,
    however it dies (SIGKILL included); it ends at once if this process is already gone."""

    def arm() -> None:  # pragma: no cover - runs in the child
        if sys.platform.startswith("linux"):
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(1, signal.SIGKILL, 0, 0, 0)  # PR_SET_PDEATHSIG
        if os.getppid() != parent:
            os._exit(1)

    return arm


def find_rs274() -> str:
    """The path of ``rs274``; ToolMissingError with the install line when it is missing."""
    exe = shutil.which("rs274")
    if exe is None:
        raise ToolMissingError(INSTALL_HINT)
    return exe


def _blocks(text: str) -> list[tuple[int, str, bool, str | None]]:
    """Each source line k of the program: (k, the line as the interpreter gets it, whether a
    marker comment numbered k goes before it, the line as typed when it is a block)."""
    out: list[tuple[int, str, bool, str | None]] = []
    lines = text.split("\n")
    if lines and lines[-1] == "":
        lines.pop()
    for k, raw in enumerate(lines, start=1):
        line = raw[:-1] if raw.endswith("\r") else raw
        stripped = line.strip()
        if not stripped or stripped.startswith("%"):
            out.append((k, line, False, None))
            continue
        if stripped[0] not in "NnOo/":  # no block number, slash or O-word to look at
            block = f"N{k} {line.lstrip()}"
            if len(block) <= MAX_LINE:
                out.append((k, block, False, line))
                continue
        typed = line
        m = _BLOCK_NUMBER.match(line)
        if m:
            line = m.group(1) + line[m.end() :]
        slash = "/" if line.lstrip().startswith("/") else ""
        body = line.lstrip()[1:] if slash else line.lstrip()
        block = f"{slash}N{k} {body}"
        if _O_CALL.match(body) or len(block) > MAX_LINE:
            # The marker names the line; a block too long to carry its number goes unnumbered
            # after it (the interpreter's calls without a number are the marker's line's).
            out.append((k, block if len(block) <= MAX_LINE else f"{slash}{body}", True, typed))
        else:
            out.append((k, block, False, typed))
    return out


def numbered(text: str, blocks: list[tuple[int, str, bool, str | None]] | None = None) -> str:
    """The program with each block numbered ``N<source line>`` (an existing N word replaced).
    Lines end at a newline only, as the interpreter reads them: a form feed or a U+2028 inside
    a comment is part of its line. A subroutine call, and a block that its number would make
    longer than the interpreter reads (:data:`MAX_LINE`), get a numbered comment before them.
    ``blocks`` is :func:`_blocks` of ``text`` when the caller has it already."""
    out = []
    for k, line, marker, _ in _blocks(text) if blocks is None else blocks:
        if marker:
            out.append(f"N{k} {_MARKER}")
        out.append(line)
    return "\n".join(out) + "\n"


#: A line that :func:`_blocks` must look at: one that starts (after whitespace) with an N word,
#: an O-word, a slash or a percent sign; the first line, and any other after its newline (a
#: search for the newline is far faster than one for each line's start). Whitespace may span
#: lines here: a hit only sends the program to :func:`_blocks`.
_FIRST_NEEDS_LOOK = re.compile(r"\s*[NnOo/%]")
_NEXT_NEEDS_LOOK = re.compile(r"\n\s*[NnOo/%]")


def plain_numbered(text: str) -> str | None:
    """:func:`numbered` of a program that needs no look at its lines, at once: no carriage
    return, no line that starts with what :func:`_blocks` looks at, every line short enough
    to carry its number; None for any other program (:func:`numbered` then reads it line by
    line)."""
    if "\r" in text or _FIRST_NEEDS_LOOK.match(text) or _NEXT_NEEDS_LOOK.search(text):
        return None
    lines = text.split("\n")
    if lines and lines[-1] == "":
        lines.pop()
    if not lines or max(map(len, lines)) + len(str(len(lines))) + 2 > MAX_LINE:
        return None
    out = [
        f"N{k} {body}" if body else line
        for k, (line, body) in enumerate(zip(lines, map(str.lstrip, lines), strict=True), 1)
    ]
    return "\n".join(out) + "\n"


def too_long(
    text: str, blocks: list[tuple[int, str, bool, str | None]] | None = None
) -> int | None:
    """The first source line longer than the interpreter reads, or None (``blocks`` as in
    :func:`numbered`)."""
    for k, _, _, typed in _blocks(text) if blocks is None else blocks:
        if typed is not None and len(typed) > MAX_LINE:
            return k
    return None


def _source_line(physical: int, text: str) -> int:
    """The source line of line ``physical`` of :func:`numbered`'s text (its markers removed)."""
    shift = 0
    for k, _, marker, _ in _blocks(text):
        if marker:
            if k + shift + 1 > physical:  # the marker of line k sits at k + shift
                break
            shift += 1
    return physical - shift


def tool_table(lengths_mm: dict[int, float], diameters_mm: dict[int, float] | None = None) -> str:
    """A LinuxCNC tool table; the standalone interpreter reads its lengths (Z offsets and
    diameters) in inches."""
    diameters = diameters_mm or {}
    lines = [
        f"T{t} P{t} Z{length / 25.4!r} D{diameters.get(t, 0.0) / 25.4!r} ;powerhead"
        for t, length in sorted(lengths_mm.items())
    ]
    return "\n".join(lines or ["T1 P1 Z0 D0 ;powerhead"]) + "\n"


def read_tool_table(path: Path) -> dict[int, float]:
    """Tool lengths (mm) of a LinuxCNC tool table file (``T<n> P<pocket> Z<length> ...
    ;comment`` a line, lengths in the machine's mm); InputError naming the line otherwise."""
    return parse_tool_table(read_tool_table_text(path), str(path))


def read_tool_table_text(path: Path) -> str:
    """The text of a tool table file; InputError when it cannot be read as UTF-8."""
    try:
        return Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError("--tool-table", str(path), "must be a readable UTF-8 tool table") from exc


def parse_tool_table(text: str, path: str) -> dict[int, float]:
    """Tool lengths (mm) of the text of a LinuxCNC tool table (see :func:`read_tool_table`)."""
    return {t: words.get("Z", 0.0) for t, words in _tool_words(text, path).items()}


def tool_diameters(text: str, path: str) -> dict[int, float]:
    """Tool diameters (mm, the D words) of the text of a LinuxCNC tool table."""
    return {t: words.get("D", 0.0) for t, words in _tool_words(text, path).items()}


def _tool_words(text: str, path: str) -> dict[int, dict[str, float]]:
    out: dict[int, dict[str, float]] = {}
    for k, line in enumerate(text.split("\n"), start=1):
        body = line.split(";", 1)[0].strip()
        if not body:
            continue
        words = {}
        for word in body.split():
            letter, value = word[:1].upper(), word[1:]
            if letter not in "TPXYZABCUVWDIJQ" or not re.fullmatch(
                r"[+-]?(\d+\.?\d*|\.\d+)", value
            ):
                raise InputError(
                    f"--tool-table {path} line {k}",
                    word,
                    "is not a tool-table word (e.g. T2 P2 Z50.0)",
                )
            words[letter] = float(value)
        if "T" not in words or words["T"] != int(words["T"]) or words["T"] <= 0:
            raise InputError(f"--tool-table {path} line {k}", body, "needs a tool number T > 0")
        for letter in "ZD":
            if not abs(words.get(letter, 0.0)) < 1e4:
                raise InputError(
                    f"--tool-table {path} line {k}", words[letter], "must be a length below 10 m"
                )
        out[int(words["T"])] = words
    return out


def parse_calls(stdout: str) -> CanonicalCalls:
    """The canonical calls in the interpreter's output, each with its source line: a call
    without a block number (``N.....``) is the last numbered line's (a subroutine's; 0 before
    the first)."""
    found = _CALLS.findall(stdout)
    numbered = [int(number) if _is_number(number) else -1 for number, _, _ in found]
    names = tuple(name for _, name, _ in found)
    lines = _carried(np.array(numbered, dtype=np.int64))
    return CanonicalCalls(lines, names, tuple(text for _, _, text in found))


def _is_number(field: str) -> bool:
    """Whether a call's block number field is a number (ASCII digits, as many as the scan
    reads: :data:`~powerhead.app.external.rs274_scan.MAX_BLOCK_DIGITS`), not ``N.....``."""
    return field.isascii() and field.isdigit() and len(field) <= MAX_BLOCK_DIGITS


def _carried(numbered: np.ndarray) -> tuple[int, ...]:
    """Each call's source line from the calls' block numbers ``numbered`` (N,): its own, or
    for −1 (none) the last one before it (0 before the first)."""
    at = np.where(numbered >= 0, np.arange(numbered.size), -1)
    np.maximum.accumulate(at, out=at)
    return tuple(np.where(at >= 0, numbered[np.maximum(at, 0)], 0).tolist())


#: Output from which the compiled scan reads the motion calls, once numba is on, bytes.
SCAN_BYTES = 256 * 1024


def parse_output(raw: bytes) -> CanonicalCalls:
    """:func:`parse_calls` of the interpreter's output ``raw`` (UTF-8, bad bytes replaced):
    for a long output once numba is on, with the motion calls and their numbers read by the
    compiled scan (:mod:`~powerhead.app.external.rs274_scan`) and only the other lines by the
    regular expression; the same calls either way."""
    from powerhead import kernels

    if len(raw) < SCAN_BYTES or not kernels.is_on():
        return parse_calls(raw.decode("utf-8", errors="replace"))
    return scanned_calls(raw)


def scanned_calls(raw: bytes) -> CanonicalCalls:
    """:func:`parse_output` by the compiled scan, whatever the output's length."""
    rows = scan(raw)
    kind = rows["kind"]
    motion = kind != OTHER
    number = rows["number"]  # the scan's own array: the regular expression's numbers go in
    found: dict[int, tuple[str, str]] = {}  # row → name, text of the other lines' calls
    for r in np.flatnonzero(~motion).tolist():
        m = _CALLS.match(raw[rows["begin"][r] : rows["end"][r]].decode("utf-8", "replace"))
        if m:
            field, name, text = m.groups()
            number[r] = int(field) if _is_number(field) else -1
            found[r] = (name, text)
    is_call = motion.copy()
    is_call[list(found)] = True
    calls = np.flatnonzero(is_call)
    names = np.array(MOTION_NAMES, dtype=object)[np.maximum(kind[calls], 0)]
    text = raw.decode("ascii") if raw.isascii() else None
    spans = map(slice, rows["arg_begin"][calls].tolist(), rows["arg_end"][calls].tolist())
    if text is not None:
        texts = list(map(text.__getitem__, spans))
    else:  # the motion lines are ASCII: each is decoded alone
        texts = [raw[span].decode("ascii") for span in spans]
    for k in np.flatnonzero(~motion[calls]).tolist():
        names[k], texts[k] = found[int(calls[k])]
    counts = np.where(motion[calls], rows["count"][calls], -1)
    return CanonicalCalls(
        _carried(number[calls]),
        tuple(names.tolist()),
        tuple(texts),
        rows["values"][calls],
        counts,
    )


def interpret(
    program: Path,
    tool_lengths_mm: dict[int, float] | None = None,
    subroutine_path: tuple[Path, ...] = (),
    tool_diameters_mm: dict[int, float] | None = None,
) -> CanonicalCalls:
    """The canonical calls of ``program``, each with its source line (0 for set-up calls; a
    subroutine's calls carry the line that called it: a numbered comment goes before each call
    line, so the interpreter's own line counts are mapped back). Subroutine files (``o<name> call``) are
    looked for in ``subroutine_path`` and then in the program's own folder.

    Raises:
        InputError: the file is missing or unreadable, the interpreter is missing, or the
            interpreter stops on an error (its message and line are in the error).
    """
    return parse_output(
        interpreter_output(program, tool_lengths_mm, subroutine_path, tool_diameters_mm)
    )


def interpreter_output(
    program: Path,
    tool_lengths_mm: dict[int, float] | None = None,
    subroutine_path: tuple[Path, ...] = (),
    tool_diameters_mm: dict[int, float] | None = None,
) -> bytes:
    """What the interpreter prints of ``program`` (:func:`interpret`'s arguments), its
    standard output as bytes; InputError as :func:`interpret` raises it."""
    exe = find_rs274()
    program = Path(program)
    if not program.is_file():
        raise InputError(str(program), None, "no such NC program file")
    if program.stat().st_size > MAX_PROGRAM_BYTES:
        raise InputError(str(program), program.stat().st_size, f"is over {MAX_PROGRAM_BYTES} bytes")
    try:
        text = program.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise InputError(str(program), None, "is not UTF-8 text") from exc
    source = plain_numbered(text)
    if source is None:
        blocks = _blocks(text)
        long_line = too_long(text, blocks)
        if long_line is not None:
            raise InputError(
                f"{program} line {long_line}",
                None,
                f"interpreter error: Command too long (LinuxCNC reads at most {MAX_LINE} "
                "characters a line)",
            )
        source = numbered(text, blocks)
    folders = [str(Path(d).resolve()) for d in (*subroutine_path, program.parent)]
    # The interpreter's inputs are files without a name (deleted when the last descriptor
    # closes, whatever ends this process), handed over as /dev/fd/N; and the interpreter dies
    # with this process (a program may loop forever).
    inputs = {
        "program": source,
        "tools": tool_table(tool_lengths_mm or {}, tool_diameters_mm),
        "params": "",
        "ini": "[RS274NGC]\nSUBROUTINE_PATH = " + ":".join(folders) + "\n",
    }
    with contextlib.ExitStack() as stack:
        fd = {}
        for key, content in inputs.items():
            handle = stack.enter_context(tempfile.TemporaryFile())
            handle.write(content.encode("utf-8"))
            handle.flush()
            handle.seek(0)
            fd[key] = handle.fileno()
        path = {key: f"/dev/fd/{n}" for key, n in fd.items()}
        # Output into files, read once at the end: a pipe would be read in small pieces
        # (a 10⁵-line program's output took 2.6 s to read through one, 0.1 s from a file).
        out_file = stack.enter_context(tempfile.TemporaryFile())
        err_file = stack.enter_context(tempfile.TemporaryFile())
        # A HOME of its own: the interpreter maps its tool table to $HOME/.tool.mmap.
        env = {**os.environ, "HOME": stack.enter_context(private_home())}
        library = buffering_library()
        if library is not None:
            env["LD_PRELOAD"] = " ".join(p for p in (str(library), env.get("LD_PRELOAD")) if p)
        try:
            returncode = subprocess.run(
                [exe, "-i", path["ini"], "-t", path["tools"], "-v", path["params"],
                 "-g", path["program"]],
                stdout=out_file,
                stderr=err_file,
                timeout=TIMEOUT,
                stdin=subprocess.DEVNULL,
                env=env,
                pass_fds=tuple(fd.values()),
                preexec_fn=_die_with_parent(os.getpid()),
            ).returncode  # fmt: skip
        except subprocess.TimeoutExpired as exc:
            raise ToolTimeoutError(f"{program}: the interpreter", TIMEOUT) from exc
        out_file.seek(0)
        err_file.seek(0)
        raw = out_file.read()
        stderr = err_file.read().decode("utf-8", errors="replace")
        program_path = path["program"]
    if returncode != 0:
        stdout = raw.decode("utf-8", errors="replace")
        message = _error_line(stdout + stderr, text)
        raise InputError(str(program), None, message.replace(program_path, program.name))
    return raw


def _error_line(output: str, source: str) -> str:
    """ "line 5: <the interpreter's message>" from the interpreter's output."""
    lines = [ln.strip() for ln in output.splitlines() if ln.strip()]
    lines = [ln for ln in lines if not _CALLS.match(ln) and ln != "executing"]
    message = lines[0] if lines else "the interpreter stopped without a message"
    where = ""
    called = re.search(r"from line: (\d+)", message)  # a subroutine not found: its call
    if called:
        line = _source_line(int(called.group(1)), source)
        message = message.replace(called.group(0), f"from line: {line}")
        return f"interpreter error, line {line}: {message}"
    for ln in reversed(lines):
        m = re.match(r"^/?N(\d+)\b", ln)
        if m:
            where = f"line {m.group(1)}: "
            break
    return f"interpreter error, {where}{message}"
