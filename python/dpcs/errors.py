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


class TooShortError(InputError):
    """A series with fewer samples than needed (attributes ``field``, ``len``, ``min``)."""

    len: int
    min: int


class NonFiniteError(InputError):
    """A NaN or infinite sample (attributes ``field``, ``index``, ``value``)."""

    index: int
    value: float
