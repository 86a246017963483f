"""Every error powerhead raises, under one root, in three kinds that say who must act.

- :class:`UserInputError`: the input must change (a head file, a number, a pose, a program);
  the CLI exits 2.
- :class:`SetupError`: the machine powerhead runs on must change (a program to install, more
  time or memory); the input may be fine. The CLI exits 4.
- :class:`InternalError`: powerhead is wrong (a defect to report); the CLI exits 70 (EX_SOFTWARE
  of sysexits.h).

Each error keeps the offending values as attributes and its message says what would be valid,
on one line, so that the CLI can print it as it is.
"""

from __future__ import annotations

from typing import ClassVar

#: The longest a value is shown in a message (a 400-digit number, a 200 kB cell are cut).
SHOWN_CHARS = 40


class _Cut:
    """A value's text cut for a message: its repr is the cut text."""

    def __init__(self, text: str) -> None:
        self.text = text

    def __repr__(self) -> str:
        return self.text


def shown(value: object) -> object:
    """``value`` as an error shows it: itself, or its repr cut to :data:`SHOWN_CHARS`."""
    text = repr(value)
    return value if len(text) <= SHOWN_CHARS else _Cut(text[: SHOWN_CHARS - 3] + "...")


def _describe(name: str, value: object, requirement: str) -> str:
    if value is None:
        return f"{name}: {requirement}"
    return f"{name} = {value!r}: {requirement}"


class PowerheadError(Exception):
    """Root of every error raised by powerhead; ``acts`` says who must act: "input",
    "setup" or "powerhead" (see the module docstring)."""

    acts: ClassVar[str] = "input"


class UserInputError(PowerheadError):
    """The input must change: it is invalid, or asks for what cannot be."""

    acts: ClassVar[str] = "input"


class SetupError(PowerheadError):
    """The machine powerhead runs on must change: a program is missing, a time or memory
    limit was reached. The same input may succeed elsewhere or with more time."""

    acts: ClassVar[str] = "setup"


class InternalError(PowerheadError):
    """powerhead itself is wrong: a defect to report (with the command that showed it)."""

    acts: ClassVar[str] = "powerhead"


class HeadDescriptionError(UserInputError, ValueError):
    """A head description (TOML file, URDF or constructor arguments) is invalid.

    Attributes:
        key: the offending key, e.g. ``"limits.q_min"``.
        value: the offending value (may be None for a missing key).
    """

    def __init__(self, key: str, value: object, requirement: str) -> None:
        self.key = key
        self.value = value
        self.requirement = requirement
        super().__init__(_describe(key, value, requirement))


class UrdfError(UserInputError, ValueError):
    """A URDF file cannot describe a powerhead head (missing loop joints, unknown links...)."""


class InputError(UserInputError, ValueError):
    """A user-supplied value (pose, leg length, file, column) is unusable.

    Attributes:
        name: what the value is, e.g. ``"q2"`` or ``"column z_tool"``.
        value: the offending value.
    """

    def __init__(self, name: str, value: object, requirement: str) -> None:
        self.name = name
        self.value = value
        self.requirement = requirement
        super().__init__(_describe(name, value, requirement))


class UnreachableError(UserInputError, ValueError):
    """A pose or set of leg lengths that no assembly of the head can realise."""


class ConvergenceError(UserInputError, RuntimeError):
    """An iterative solver stopped without meeting its tolerance (the pose or legs asked for are
    too close to a singularity or the boundary for it).

    Attributes:
        residual: the final residual, in m.
        tolerance: the tolerance it had to meet, in m.
    """

    def __init__(self, what: str, residual: float, tolerance: float) -> None:
        self.residual = residual
        self.tolerance = tolerance
        super().__init__(
            f"{what} did not converge: residual {residual:.3e} m > tolerance {tolerance:.1e} m"
        )


class ToolMissingError(SetupError, RuntimeError):
    """A program powerhead runs (LinuxCNC's rs274) is not installed; the message says how to
    install it. The machine's set-up, not the user's input."""


class ToolTimeoutError(SetupError, RuntimeError):
    """A program powerhead runs did not finish within its time limit (s)."""

    def __init__(self, what: str, seconds: float) -> None:
        self.seconds = seconds
        super().__init__(f"{what} took over {seconds:g} s and was stopped")


class CoreSubsetError(InternalError):
    """A kernel uses Python outside the core subset that the translator renders as C and ST.

    A developer's error, found when the kernels are translated: the CLI shows it as the defect
    it is, never as bad input."""

    def __init__(self, name: str, where: object, what: str) -> None:
        # A place (file:line, another function) is shown whole: it is what the developer needs.
        place = where if isinstance(where, str) else shown(where)
        super().__init__(f"{name} ({place}): {what}")


class PlannerError(InternalError, RuntimeError):
    """The trajectory model could not time a program (no verdict is given then): a case the
    model should cover and does not."""


class CertificationError(UserInputError):
    """The certified check could not be proven for a head and box (e.g. its workspace is
    empty).

    Attributes:
        reason: why, in one line (e.g. "its workspace is empty", or the proof's unsettled cells).
    """

    def __init__(self, reason: str) -> None:
        self.reason = reason
        super().__init__(reason)


class FitFailed(InternalError, RuntimeError):
    """The linear programme of a certified check's fit could not be solved (HiGHS's simplex
    and its interior point both failed): powerhead's numerics failed, not the head, so it is
    never cached as the head's failure."""


class ProofStopped(CertificationError, SetupError):
    """A certified check's derivation stopped at its time or memory limit: not a property of the
    head (another try with more time may prove it), so it is never cached as a failure."""

    acts: ClassVar[str] = "setup"


class MemoryStopped(ProofStopped):
    """A certified check's derivation passed its resident-memory limit (``--max-memory``):
    the machine's set-up, not the head, so never cached."""


class Terminated(KeyboardInterrupt):
    """SIGTERM, turned into an exception where a command must stop its helpers first (a Dask
    cluster); the CLI exits with 143, as a shell does for a process that SIGTERM ended."""
