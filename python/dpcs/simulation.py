"""Running scenarios: :class:`Simulation` (whole run or step by step) and :func:`run_many`.

Stepping happens in Rust with the GIL released, in chunks of 200 steps; between chunks the
progress callback runs and Ctrl-C is honoured (``KeyboardInterrupt``; the simulation stays
where it stopped and ``run()`` continues it). SIGTERM, when the process has no handler of its
own, stops the run the same way and raises :class:`~dpcs.errors.Terminated` (exit status 143
if uncaught), so a killed batch job leaves a complete ``*.partial.mcap`` rather than a torn file.

Batches: :func:`run_many` runs scenarios on Rust threads in this process. For sweeps that also
need Python work per run, or more isolation, use processes — a :class:`Scenario` pickles as
its JSON::

    from concurrent.futures import ProcessPoolExecutor
    def sd_of(s):                      # module-level, so it pickles
        return [m.std for m in dpcs.Simulation(s).run().metrics]
    with ProcessPoolExecutor() as pool:
        sds = list(pool.map(sd_of, scenarios))

Beyond one machine the same function works unchanged as a Ray task (``ray.remote(sd_of)``) or
with Dask (``client.map(sd_of, scenarios)``); ship the scenarios (small JSON) and return the
metrics rather than whole records, which are large (samples × pantographs × stages).
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import threading
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

from . import _dpcs
from .config import Scenario
from .errors import Terminated, out_of_range
from .metrics import En50318Metrics
from .progress import ProgressBar

__all__ = ["Simulation", "SimulationResult", "run_many"]

Array = npt.NDArray[np.float64]


def _raise_terminated(signum: int, frame: object) -> None:
    raise Terminated()


@contextlib.contextmanager
def _progress_callback(
    progress: Union[Callable[[int, int], object], bool, None], description: str, unit: str
) -> Any:
    """The callback a run reports to: ``True`` a :class:`ProgressBar` closed afterwards, a
    callable as it is, ``None``/``False`` none."""
    if progress is True:
        with ProgressBar(description, unit=unit) as bar:
            yield bar
    else:
        yield progress or None


@contextlib.contextmanager
def _sigterm_stops_runs() -> Any:
    """While stepping: SIGTERM raises :class:`Terminated` at the next chunk boundary (Rust polls
    Python's signal handlers there), so the run log is closed as a partial file. Only when the
    process has the default action (an application's own handler wins) and only on the main
    thread (the one where Python may install handlers)."""
    installed = (
        threading.current_thread() is threading.main_thread()
        and signal.getsignal(signal.SIGTERM) == signal.SIG_DFL
    )
    if installed:
        signal.signal(signal.SIGTERM, _raise_terminated)
    try:
        yield
    finally:
        if installed:
            signal.signal(signal.SIGTERM, signal.SIG_DFL)


@dataclass(frozen=True)
class SimulationResult:
    """The record of a run (arrays are float64 copies; pantograph index 0 leads).

    Shapes: ``time`` (n,); ``x``, ``contact_force``, ``control_force`` (pantographs, n);
    ``displacement``, ``velocity`` (pantographs, stages, n), stage 0 = head; ``field_time`` (m,);
    ``support_x`` (supports,); ``uplift`` (supports, m) contact-wire uplift at each support [m];
    ``dropper_force`` (droppers, m) if recorded. ``metrics`` holds the EN 50318 metrics of each
    pantograph over its own passage of the analysed section (empty for an unfinished run).
    ``mcap`` is the finished MCAP run log of the ``run`` that returned this result, if one was
    written. For a controlled scenario ``control_force`` is the force each actuator applied
    (after saturation and delay) and ``control`` the closed loop's report (the ``control``
    object of ``dpcs run --json``: per pantograph ``design`` (gain, γ), ``u_max_abs_n``,
    ``saturated_commands``, ``commands``, ``estimation_rmse``, ``label``,
    ``reference_force_n``, ``feedforward``; ``loop_wall_s``; ``warnings``);
    ``control`` is ``None`` for passive pantographs.
    """

    time: Array
    x: Array
    contact_force: Array
    control_force: Array
    displacement: Array
    velocity: Array
    field_time: Array
    support_x: Array
    uplift: Array
    dropper_force: Array
    steps: int
    unsettled_steps: int
    wall_s: float
    section: Tuple[float, float]
    windows: List[Tuple[float, float]]
    metrics: List[En50318Metrics] = field(default_factory=list)
    mcap: Optional[Path] = None
    control: Optional[Dict[str, Any]] = None

    @property
    def n_pantographs(self) -> int:
        """Pantographs on the train."""
        return int(self.contact_force.shape[0])

    @property
    def sample_rate_hz(self) -> float:
        """Sample rate of the pantograph signals [Hz]."""
        return float(1.0 / (self.time[1] - self.time[0])) if self.time.size > 1 else float("nan")

    def frames(self) -> Dict[str, Any]:
        """The series as pandas DataFrames (:func:`dpcs.series.frames`): ``pantographs``,
        ``supports``, ``droppers`` (when recorded), ``positions``."""
        from .series import frames

        return frames(self)

    def write_series(self, directory: Union[str, Path], format: str = "csv") -> List[Path]:
        """Writes :meth:`frames` into ``directory`` as CSV (the columns and numbers of
        ``dpcs run --series``) or Parquet (:func:`dpcs.series.write_series`)."""
        from .series import write_series

        return write_series(self, directory, format)

    def window(self, pantograph: int) -> slice:
        """Samples of ``pantograph``'s passage over the analysed section."""
        ta, tb = self.windows[pantograph]
        a = int(np.searchsorted(self.time, ta - 1e-12, side="left"))
        b = int(np.searchsorted(self.time, tb + 1e-12, side="right"))
        return slice(a, max(a, b))


def _result(
    sim: "_dpcs.Simulation", finished: bool, mcap: Optional[Path] = None
) -> SimulationResult:
    a = sim.arrays()
    report = sim.control_json()
    section, windows = sim.passage()
    metrics = (
        [En50318Metrics(**m) for m in json.loads(sim.metrics_json())] if finished else []
    )
    return SimulationResult(
        time=a["time"],
        x=a["x"],
        contact_force=a["contact_force"],
        control_force=a["actuator_force"],
        displacement=a["displacement"],
        velocity=a["velocity"],
        field_time=a["field_time"],
        support_x=a["support_x"],
        uplift=a["support_uplift"],
        dropper_force=a["dropper_force"],
        steps=int(a["steps"]),
        unsettled_steps=int(a["unsettled_steps"]),
        wall_s=float(a["wall_s"]),
        section=tuple(section),  # type: ignore[arg-type]
        windows=[tuple(w) for w in windows],  # type: ignore[misc]
        metrics=metrics,
        mcap=mcap,
        control=None if report is None else json.loads(report),
    )


class Simulation:
    """A compiled scenario: the catenary is shape-found and the model built on construction."""

    def __init__(self, scenario: Optional[Scenario] = None) -> None:
        self.scenario = Scenario() if scenario is None else scenario
        self._sim = _dpcs.Simulation(self.scenario.to_json())

    @classmethod
    def _wrap(cls, sim: "_dpcs.Simulation", scenario: Scenario) -> "Simulation":
        obj = object.__new__(cls)
        obj.scenario = scenario
        obj._sim = sim
        return obj

    def run(
        self,
        progress: Union[Callable[[int, int], object], bool, None] = None,
        *,
        mcap: Union[str, "os.PathLike[str]", None] = None,
    ) -> SimulationResult:
        """Runs to the end of the passage; ``progress(done_steps, total_steps)`` is called about
        every 200 steps (``progress=True``: a :class:`~dpcs.ProgressBar`). Returns the whole
        record with the metrics.

        ``mcap="run.mcap"`` writes the MCAP run log of the root package (``dpcs run --mcap``:
        per pantograph ``/lp/contact_force``, ``/lp/state``, …, ``/catenary/uplift``, then
        ``/run/metrics``; every ``recording.decimation``-th step) from the current step to the
        end; without it the scenario's ``recording.mcap`` is used, if set. If the run stops
        early (an error, Ctrl-C, SIGTERM, a raising ``progress``) the file is left complete and readable
        as ``run.partial.mcap``, and the exception's ``mcap`` attribute names it."""
        with _progress_callback(progress, "run", "steps") as callback, _sigterm_stops_runs():
            path = self._sim.run(callback, None if mcap is None else os.fspath(mcap))
        return _result(self._sim, self.done, None if path is None else Path(path))

    def checkpoint(self) -> str:
        """The run so far as JSON text — the plant state, the record and, in closed loop, the
        estimators, sensor and actuator generators, delay lines and feedforward learners —
        for :meth:`resume`. Raises the loop's error if the closed loop has failed."""
        return str(self._sim.checkpoint_json())

    @classmethod
    def resume(cls, scenario: Scenario, checkpoint: str) -> "Simulation":
        """A simulation of ``scenario`` continued from ``checkpoint`` (:meth:`checkpoint` of a
        run of the same scenario, e.g. read back from a file): it is built again (a controlled
        scenario's design included) and then continues bit-identically to the run the
        checkpoint was taken on. A checkpoint of another scenario raises
        :class:`~dpcs.InvalidError` naming the mismatched ``checkpoint.*`` field."""
        return cls._wrap(_dpcs.Simulation.resume(scenario.to_json(), checkpoint), scenario)

    def step(self, n: int = 1, actuator_forces: Optional[Sequence[float]] = None) -> float:
        """Takes ``n`` steps with the scenario's actuation (closed loop or passive) or with
        ``actuator_forces`` [N], one per pantograph, held over the ``n`` steps (the closed loop
        does not see those); returns the time [s]. Steps taken here are not logged to MCAP."""
        forces = None if actuator_forces is None else [float(f) for f in actuator_forces]
        return self._sim.step(int(n), forces)

    def result(self) -> SimulationResult:
        """The record so far (metrics only once the run is complete)."""
        return _result(self._sim, self.done)

    @property
    def done(self) -> bool:
        """Whether the passage is complete."""
        return self._sim.step_index >= self._sim.n_steps

    @property
    def is_controlled(self) -> bool:
        """Whether the scenario runs in closed loop (it has a ``control`` section)."""
        return self._sim.is_controlled

    @property
    def u_max_n(self) -> Optional[float]:
        """The actuator force bound [N] of a controlled scenario (``None`` if passive)."""
        return self._sim.u_max_n

    @property
    def time(self) -> float:
        """Current time [s]."""
        return self._sim.time

    @property
    def step_index(self) -> int:
        """Steps taken."""
        return self._sim.step_index

    @property
    def n_steps(self) -> int:
        """Steps of the whole passage."""
        return self._sim.n_steps

    @property
    def n_dof(self) -> int:
        """Unknowns of the model."""
        return self._sim.n_dof

    @property
    def build_s(self) -> float:
        """Seconds spent shape-finding the catenary and building the model."""
        return self._sim.build_s

    @property
    def contact_force(self) -> Array:
        """Current contact force of each pantograph [N]."""
        return self._sim.contact_force

    def __repr__(self) -> str:
        return (
            f"Simulation(step {self.step_index}/{self.n_steps}, t = {self.time:.3f} s, "
            f"{self.n_dof} DOFs, speed_kmh={self.scenario.speed_kmh})"
        )


def run_many(
    scenarios: Sequence[Scenario],
    *,
    threads: Optional[int] = None,
    progress: Union[Callable[[int, int], object], bool, None] = None,
) -> List[SimulationResult]:
    """Runs every scenario to the end on Rust threads (default: one per core; ``threads`` ≥ 1)
    with the GIL released; results in input order. ``progress(finished_runs, total_runs)`` is
    called once at the start and whenever a run finishes (``progress=True``: a
    :class:`~dpcs.ProgressBar` over the runs). Ctrl-C (or a raising ``progress``)
    cancels the whole batch: runs under way stop at their next chunk and leave their run logs
    as ``*.partial.mcap``, the others never start. A scenario whose ``recording.mcap`` is set
    writes its run log there."""
    if threads is not None and threads < 1:
        raise out_of_range("threads", threads, ">= 1 (or None: one per core)")
    with _progress_callback(progress, "batch", "runs") as callback, _sigterm_stops_runs():
        sims = _dpcs.run_many([s.to_json() for s in scenarios], threads, callback)
    return [_result(s, True) for s in sims]
