"""Exceptions raised by dpcs.

Every Rust error variant has its own class here, all under :class:`DpcsError`. Faults in the
caller's input also subclass :class:`ValueError`, so ``except ValueError`` keeps working. The
Rust message is the exception's text, and the variant's fields are attributes (``field`` always
names the offending argument or setting).
"""

from __future__ import annotations

__all__ = [
    "DpcsError",
    "InputError",
    "OutOfRangeError",
    "InvalidError",
    "TooShortError",
    "NonFiniteError",
    "SimulationError",
    "DivergedError",
    "OffTheWireError",
    "NotPositiveDefiniteError",
    "SolverError",
    "RecordError",
    "ControlError",
    "Terminated",
]


class DpcsError(Exception):
    """Base class of every dpcs error."""


class InputError(DpcsError, ValueError):
    """Bad input: a value, array or setting the caller has to change."""

    field: str


class OutOfRangeError(InputError):
    """A number outside its admissible range (attributes ``field``, ``value``, ``expected``)."""

    value: float
    expected: str


class InvalidError(InputError):
    """A structurally inconsistent input (attributes ``field``, ``reason``)."""

    reason: str


def invalid(field: str, reason: str) -> InvalidError:
    """An :class:`InvalidError` naming ``field``, worded as the Rust errors are."""
    err = InvalidError(f"{field} is invalid: {reason}")
    err.field = field
    err.reason = reason
    return err


def out_of_range(field: str, value: float, expected: str) -> OutOfRangeError:
    """An :class:`OutOfRangeError` naming ``field``, worded as the Rust errors are."""
    err = OutOfRangeError(f"{field} = {value!r} is out of range: expected {expected}")
    err.field = field
    err.value = value
    err.expected = expected
    return err


class TooShortError(InputError):
    """A series with fewer samples than needed (attributes ``field``, ``len``, ``min``)."""

    len: int
    min: int


class NonFiniteError(InputError):
    """A NaN or infinite sample (attributes ``field``, ``index``, ``value``)."""

    index: int
    value: float


class SimulationError(DpcsError):
    """A run or estimator step that could not be completed (not an input fault)."""


class DivergedError(SimulationError):
    """The solution exceeded the divergence limit or became non-finite (attributes ``step``,
    ``time``, ``place``, ``value``, ``limit``)."""

    step: int
    time: float
    place: str
    value: float
    limit: float


class OffTheWireError(SimulationError):
    """A pantograph ran off the contact wire (attributes ``pantograph``, ``x``, ``time``)."""

    pantograph: int
    x: float
    time: float


class NotPositiveDefiniteError(SimulationError):
    """A matrix lost positive definiteness (attribute ``step``; ``time`` for the simulator,
    ``what`` for estimators)."""

    step: int


class SolverError(DpcsError):
    """The SDP solver refused the problem data (before iterating)."""


class RecordError(DpcsError, OSError):
    """A scenario file or MCAP run log could not be read or written (file system, writer)."""


class ControlError(DpcsError):
    """The controller design found no certified gain, or the closed loop failed during a run
    (its estimator); not an input fault."""


class Terminated(SystemExit):
    """SIGTERM arrived while :meth:`Simulation.run` or :func:`run_many` was stepping. The run
    stopped at the next chunk boundary and its MCAP log, if any, was left complete as
    ``*.partial.mcap`` (attribute ``mcap``, as for ``KeyboardInterrupt``). Uncaught, the
    interpreter exits with status 143 (128 + SIGTERM), as ``dpcs run`` does. A
    ``SystemExit``, not an ``Exception``: ``except Exception`` does not swallow a termination."""

    def __init__(self) -> None:
        super().__init__(143)

    def __str__(self) -> str:
        return "terminated by SIGTERM"
