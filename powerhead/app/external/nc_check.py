"""An NC program file, checked: LinuxCNC's interpreter, then the dense check of every move."""

from __future__ import annotations

import threading
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from powerhead.app.external.rs274 import interpret, scanned_calls
from powerhead.limits.checks.as_built_check import AsBuiltExactCheck
from powerhead.limits.checks.check import Check
from powerhead.limits.paths.axis_limits import AxisLimits
from powerhead.limits.paths.canonical import CanonicalCalls, program_from_calls
from powerhead.limits.paths.nc_program import (
    Braking,
    MachineGuard,
    ProgramResult,
    check_program,
)
from powerhead.limits.stores.axis_store import axis_limits_for
from powerhead.robot.as_built import AsBuiltHead, built_only, drawing_of
from powerhead.robot.head import Head
from powerhead.robot.machine import Machine


def check_nc_file(
    program: str | Path,
    head: Head | AsBuiltHead | None = None,
    machine: Machine | None = None,
    *,
    step_mm: float = 1.0,
    step_deg: float = 0.5,
    methods: Sequence[str] = (),
    tool_lengths_mm: dict[int, float] | None = None,
    start: tuple[float, float, float, float, float] | None = None,
    subroutine_path: tuple[Path, ...] = (),
    tool_diameters_mm: dict[int, float] | None = None,
    max_seconds: float | None = None,
    max_memory_mb: float | None = None,
) -> ProgramResult:
    """Check the G-code file ``program`` on ``head`` (default: the paper's) and ``machine``
    (default: :class:`~powerhead.robot.machine.Machine`); ``methods`` names leg-length checks
    ("paper", "certified", "exact") whose verdicts along the program are reported too; the
    first move starts at ``start`` (X, Y, Z mm, A, B deg; default the home pose, the origin);
    subroutine files are looked for in ``subroutine_path``, then beside the program; tool
    lengths and diameters (cutter compensation) are in mm; a certified check that must be
    derived gets ``max_seconds`` and ``max_memory_mb``. A head as built (``head``) is checked
    by its own kinematics and exact check, and so are the exact and certified checks named in
    ``methods`` (its own certified check: its proven cubes of readings); the paper's check is
    the drawing's, given the legs' readings as a controller would give them.

    Raises:
        InputError: a missing file, the interpreter stopping on an error in the program, a
            step that is not positive or is absurdly small.
        ToolMissingError: rs274 is not installed (the message says how to install it).
        ToolTimeoutError: the interpreter ran past its time limit.
    """
    head = head or Head()
    machine = machine or Machine()
    limits = axis_limits_for(head, machine)
    warm = _warm_up(head, machine, limits) if is_long(Path(program)) else None
    try:
        calls = interpret(Path(program), tool_lengths_mm, subroutine_path, tool_diameters_mm)
        moves = program_from_calls(calls, start)
        checks: dict[str, Check] = {}
        if methods:
            checks = {
                m: _named_check(m, head, max_seconds, max_memory_mb) for m in dict.fromkeys(methods)
            }
    finally:
        if warm is not None:  # never left compiling while this process ends
            warm.join()
    return check_program(
        head,
        machine,
        moves,
        step_mm,
        step_deg,
        checks,
        limits,
        guard=machine_guard(head, limits),
    )


def _named_check(
    method: str,
    head: Head | AsBuiltHead,
    max_seconds: float | None,
    max_memory_mb: float | None,
) -> Check:
    """The check ``method`` of ``head``: a head as built's own exact and certified checks, the
    paper's check of its drawing (on the legs' readings, as a controller would give them)."""
    from powerhead.limits.stores.check_store import check_for

    built = built_only(head)
    if built is not None and method == "exact":
        return AsBuiltExactCheck(built)
    if built is not None and method == "certified":
        from powerhead.limits.stores.as_built_check_store import as_built_certified_check

        return as_built_certified_check(built, max_seconds=max_seconds, max_memory_mb=max_memory_mb)
    return check_for(method, drawing_of(head), max_seconds=max_seconds, max_memory_mb=max_memory_mb)


def machine_guard(head: Head | AsBuiltHead, limits: AxisLimits) -> MachineGuard:
    """The exported machine's guard, for the program check to predict where it stops: the
    head's exact check (a head as built's own) and the guard's stop rule. The exact kernel
    alone decides the 3·10⁵ samples of a 10⁵-line program in 0.1 s on both cores; loading a
    stored certified check to ask first would cost ten times that."""
    from powerhead.limits.checks.box import OperatingBox
    from powerhead.limits.checks.exact_check import ExactCheck
    from powerhead.limits.checks.head_kernel import head_params
    from powerhead.limits.controller.machine_guard_kernel import machine_stop_model

    stop = machine_stop_model(limits.acceleration)
    braking = Braking(stop.axis_accel, stop.latency, stop.brake_fraction, stop.still_speed)
    p = head_params(head, OperatingBox())
    built = built_only(head)
    if built is not None:
        return MachineGuard(p, braking, AsBuiltExactCheck(built))
    return MachineGuard(p, braking, ExactCheck(drawing_of(head)))


#: Programs of at least this many bytes (about 2 000 lines) start the compiled kernels while
#: the interpreter runs: they will need them (:data:`~powerhead.limits.paths.nc_program.
#: PYTHON_SAMPLES`), and loading them takes about a second.
WARM_UP_BYTES = 64 * 1024


def is_long(program: Path) -> bool:
    """Whether ``program`` is long enough to start the compiled kernels early (:data:`WARM_UP_BYTES`)."""
    try:
        return program.stat().st_size >= WARM_UP_BYTES
    except OSError:
        return False  # interpret() reports the file


#: A line of the interpreter's output, for the warm-up to load the compiled scan.
_SCAN_SAMPLE = b"   1 N1     STRAIGHT_FEED(1.0000, 0.0000, 0.0000, 0.0000, 0.0000, 0.0000)\n"


def _warm_up(head: Head | AsBuiltHead, machine: Machine, limits: AxisLimits) -> threading.Thread:
    """A thread that switches numba on and loads the check's kernels, by checking a two-move
    program, and the scan of the interpreter's output, while this process waits for the
    interpreter (another process, on another core)."""
    from powerhead.kernels import switch_on

    calls = CanonicalCalls(
        (1, 2, 3),
        ("SET_FEED_RATE", "STRAIGHT_FEED", "STRAIGHT_FEED"),
        ("1000", "1, 0, 0, 1, 0, 0", "0, 1, 0, 0, 1, 0"),
    )

    def run() -> None:
        try:
            switch_on()
            guard = machine_guard(head, limits)
            check_program(head, machine, program_from_calls(calls), limits=limits, guard=guard)
            guard.stops_on_way(np.full((1, 3), 0.7), np.zeros((1, 3)), np.zeros(1))
            scanned_calls(_SCAN_SAMPLE)  # the output's scan, for when the interpreter ends
        except Exception:  # only a head start: the real check reports its errors
            pass

    thread = threading.Thread(target=run, name="powerhead-kernel-warm-up", daemon=True)
    thread.start()
    return thread
