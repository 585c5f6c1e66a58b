"""Progress a person reads: :class:`ProgressBar`, a ``progress(done, total)`` callback for
:meth:`Simulation.run <dpcs.Simulation.run>` and :func:`~dpcs.run_many`.

With `tqdm <https://tqdm.github.io>`_ installed it drives a tqdm bar; otherwise it rewrites one
line in place on a terminal (``\\r``) and stays silent when the stream is not a terminal (a log
file or a captured notebook cell would otherwise collect every update on one growing line).
``Simulation.run(progress=True)`` uses one::

    sim.run(progress=True)                       # a bar while it runs
    with dpcs.ProgressBar("passive") as bar:     # or one of your own
        sim.run(bar)
"""

from __future__ import annotations

import sys
from typing import Any, Optional, TextIO

__all__ = ["ProgressBar"]


class ProgressBar:
    """A ``progress(done, total)`` callback shown as a bar labelled ``description``.

    ``unit`` names what is counted (``"steps"`` for a run, ``"runs"`` for a batch). Output goes
    to ``stream`` (default ``sys.stderr``). :meth:`close` (or leaving a ``with`` block) ends the
    line; calling the bar after that does nothing."""

    def __init__(
        self, description: str = "", *, unit: str = "steps", stream: Optional[TextIO] = None
    ) -> None:
        self.description = description
        self.unit = unit
        self._stream = stream if stream is not None else sys.stderr
        self._tqdm: Any = None
        self._done = 0
        self._closed = False
        self._drawn = False
        try:
            from tqdm import tqdm  # type: ignore[import-not-found]
        except ImportError:
            self._tqdm_class = None
        else:
            self._tqdm_class = tqdm

    def __call__(self, done: int, total: int) -> None:
        if self._closed:
            return
        if self._tqdm_class is not None:
            if self._tqdm is None:
                self._tqdm = self._tqdm_class(
                    total=total, desc=self.description, unit=self.unit, file=self._stream
                )
            self._tqdm.update(done - self._done)
        elif self._is_terminal():
            pct = 100.0 * done / total if total else 100.0
            label = f"{self.description} " if self.description else ""
            self._stream.write(f"\r{label}{pct:5.1f} % ({done}/{total} {self.unit})")
            self._stream.flush()
            self._drawn = True
        self._done = done

    def close(self) -> None:
        """Ends the bar (a newline after the in-place line)."""
        if self._closed:
            return
        self._closed = True
        if self._tqdm is not None:
            self._tqdm.close()
        elif self._drawn:
            self._stream.write("\n")
            self._stream.flush()

    def _is_terminal(self) -> bool:
        isatty = getattr(self._stream, "isatty", None)
        return bool(isatty and isatty())

    def __enter__(self) -> "ProgressBar":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
