"""Studies beyond one run: sweeps and Monte-Carlo designs over scenario fields, run on any
executor, results as one tidy table (one row per run).

A *point* maps dotted scenario keys (the JSON form's names, list entries by index) to values::

    {"speed_kmh": 340.0, "control.delay.max_ms": 30.0, "pantographs.1.offset_m": 200.0}

:func:`grid` crosses value lists, :func:`random_points` draws ranges (seeded); :func:`run_study`
runs every point on an executor — local processes by default, or anything with the
``concurrent.futures`` ``submit``/``result`` surface: a Dask ``distributed.Client`` as it is
(run through its executor with ``pure=False``, so a retry is a new run), Ray through
:class:`RayExecutor` (Ray has no ``concurrent.futures`` executor of its own). Tasks and results
are small picklable values — scenario JSON in, a flat dict out; no shared state — so every
backend gives the same table, row for row (``wall_s`` aside). For a controlled point the same
scenario without ``control`` runs once as its passive baseline and the row gets the SD reduction
per pantograph. A point that fails — bad input or a run that stops — is retried ``retries`` times
and then kept as a row with ``ok = False`` and the error's type, field and message; nothing is
dropped (bad input — :class:`~dpcs.InputError`, e.g. a speed out of its bound — is not retried).
Study runs write no MCAP run logs (``recording.mcap`` is cleared: the runs would share one path).

Columns of a row: the point's keys; ``ok``, ``error``, ``error_type``, ``error_field``,
``attempts``, ``wall_s``; per pantograph ``i`` (0 leads) the EN 50318 statistics
``p{i}_mean_n``, ``p{i}_std_n``, ``p{i}_stat_max_n``, ``p{i}_stat_min_n``, ``p{i}_max_n``,
``p{i}_min_n``, ``p{i}_loss_pct``, ``p{i}_uplift_max_mm``; for controlled points
``p{i}_u_max_abs_n``, ``p{i}_saturated_commands``, ``p{i}_sd_reduction_pct``, ``p{i}_ff_diverged``.
"""

from __future__ import annotations

import csv
import itertools
import os
import threading
import time
from concurrent.futures import Executor, Future, ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Dict, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np

from .config import Scenario
from ._files import _finished_file
from .errors import DpcsError, InputError, InvalidError, invalid

__all__ = [
    "Point",
    "RayExecutor",
    "StudyTable",
    "evaluate",
    "grid",
    "random_points",
    "run_study",
    "with_fields",
]

Point = Dict[str, Any]




def with_fields(scenario: Scenario, point: Mapping[str, Any]) -> Scenario:
    """``scenario`` with every dotted key of ``point`` set. An unknown key, or a key inside a
    section the scenario does not have (``control.*`` on a passive scenario), raises
    :class:`InvalidError` naming it; values are then validated as for any scenario."""
    data = scenario.to_dict()
    for key, value in point.items():
        parts = key.split(".")
        node: Any = data
        for depth, part in enumerate(parts):
            here = ".".join(parts[: depth + 1])
            last = depth == len(parts) - 1
            if isinstance(node, list):
                if not part.isdigit() or int(part) >= len(node):
                    raise invalid(key, f"{here} is not an index of a {len(node)}-entry list")
                index: Union[int, str] = int(part)
            elif isinstance(node, dict):
                if part not in node:
                    raise invalid(key, f"no field {here}")
                index = part
            else:
                raise invalid(key, f"{'.'.join(parts[:depth])} is not a section")
            if last:
                node[index] = value
            else:
                if node[index] is None:
                    raise invalid(key, f"section {here} is not set in the base scenario")
                node = node[index]
    return Scenario.from_dict(data)


def grid(axes: Mapping[str, Sequence[Any]]) -> List[Point]:
    """Every combination of the axes' values (the last axis varies fastest)."""
    keys = list(axes)
    for k in keys:
        if len(axes[k]) == 0:
            raise invalid(k, "an axis needs at least one value")
    return [dict(zip(keys, combo)) for combo in itertools.product(*(axes[k] for k in keys))]


def random_points(
    ranges: Mapping[str, Union[Tuple[float, float], Sequence[Any]]], n: int, *, seed: int = 0
) -> List[Point]:
    """``n`` points drawn independently (numpy PCG64 seeded with ``seed``): a ``(lo, hi)``
    tuple of numbers is uniform on ``[lo, hi)``; a list is a uniform choice among its entries."""
    if n < 1:
        raise invalid("n", f"{n} points: at least 1 needed")
    rng = np.random.default_rng(seed)
    points: List[Point] = [{} for _ in range(n)]
    for key, spec in ranges.items():
        if isinstance(spec, tuple):
            if len(spec) != 2 or not all(np.isfinite(spec)) or not spec[0] <= spec[1]:
                raise invalid(key, f"range {spec!r}: needs (lo, hi), finite, lo <= hi")
            values = rng.uniform(spec[0], spec[1], n)
            for p, v in zip(points, values):
                p[key] = float(v)
        else:
            if len(spec) == 0:
                raise invalid(key, "a choice needs at least one entry")
            picks = rng.integers(0, len(spec), n)
            for p, i in zip(points, picks):
                p[key] = spec[int(i)]
    return points


def _metrics_columns(row: Dict[str, Any], metrics: Sequence[Any]) -> None:
    for i, m in enumerate(metrics):
        row[f"p{i}_mean_n"] = m.mean
        row[f"p{i}_std_n"] = m.std
        row[f"p{i}_stat_max_n"] = m.stat_max
        row[f"p{i}_stat_min_n"] = m.stat_min
        row[f"p{i}_max_n"] = m.max
        row[f"p{i}_min_n"] = m.min
        row[f"p{i}_loss_pct"] = m.loss_pct
        row[f"p{i}_uplift_max_mm"] = m.uplift_max_mm


def evaluate(scenario_json: str) -> Dict[str, Any]:
    """Runs one scenario (its JSON) to the end and returns its row's measured columns. Raises
    what the run raises. Module-level, so executors can pickle it."""
    from .simulation import Simulation

    start = time.perf_counter()
    result = Simulation(Scenario.from_json(scenario_json)).run()
    row: Dict[str, Any] = {"wall_s": time.perf_counter() - start}
    _metrics_columns(row, result.metrics)
    if result.control is not None:
        for i, p in enumerate(result.control.get("pantographs", [])):
            row[f"p{i}_u_max_abs_n"] = p["u_max_abs_n"]
            row[f"p{i}_saturated_commands"] = p["saturated_commands"]
            ff = p.get("feedforward")
            row[f"p{i}_ff_diverged"] = None if ff is None else bool(ff["diverged"])
    return row


def _error_columns(err: BaseException) -> Dict[str, Any]:
    return {
        "ok": False,
        "error_type": type(err).__name__,
        "error_field": getattr(err, "field", None),
        "error": str(err),
    }


@dataclass
class StudyTable:
    """The rows of a study, in point order (one per point, failures included)."""

    rows: List[Dict[str, Any]]

    def columns(self) -> List[str]:
        """Every column, in first-seen order."""
        seen: Dict[str, None] = {}
        for r in self.rows:
            for k in r:
                seen.setdefault(k, None)
        return list(seen)

    def failures(self) -> List[Dict[str, Any]]:
        """The rows whose run failed."""
        return [r for r in self.rows if not r.get("ok")]

    def column(self, name: str) -> List[Any]:
        """One column (``None`` where a row lacks it)."""
        return [r.get(name) for r in self.rows]

    def to_pandas(self) -> Any:
        """A pandas DataFrame (needs pandas)."""
        import pandas as pd

        return pd.DataFrame(self.rows, columns=self.columns())

    def to_polars(self) -> Any:
        """A polars DataFrame (needs polars)."""
        import polars as pl

        cols = self.columns()
        return pl.DataFrame([{c: r.get(c) for c in cols} for r in self.rows])

    def to_csv(self, path: Union[str, "os.PathLike[str]"]) -> Path:
        """Writes CSV (written beside the target, then renamed: finished or absent)."""
        cols = self.columns()

        def write(f: Any) -> None:
            w = csv.DictWriter(f, fieldnames=cols)
            w.writeheader()
            for r in self.rows:
                w.writerow({c: r.get(c) for c in cols})

        return _finished_file(Path(path), write, text=True)

    def to_parquet(self, path: Union[str, "os.PathLike[str]"]) -> Path:
        """Writes Parquet through pandas (needs pandas and pyarrow); finished or absent."""
        frame = self.to_pandas()
        return _finished_file(Path(path), lambda f: frame.to_parquet(f), text=False)


class RayExecutor(Executor):
    """A :class:`concurrent.futures.Executor` whose calls run as Ray tasks, for
    :func:`run_study` on a Ray cluster (Ray has no executor of this kind; ``ray.util``'s pools
    have another surface). ``options`` are Ray's task options (``num_cpus=1``, ``max_retries``,
    …). Connect first with ``ray.init(...)`` (``address=...`` for a cluster, nothing for a local
    instance); without it Ray starts a local instance at the first task, as it always does.

    A task's own exception is raised from ``result()`` as the task raised it (Ray's
    ``RayTaskError`` wrapper taken off, its ``cause`` kept), so a failed point's row reads the same
    as on local processes or Dask; Ray's own failures (a worker that died, a lost object) are
    raised as Ray raises them. :meth:`shutdown` waits for (or cancels) this executor's tasks and
    leaves the Ray connection open: it belongs to the caller."""

    def __init__(self, **options: Any) -> None:
        import ray  # type: ignore[import-not-found]

        self._ray = ray
        self._options = options
        self._remote: Dict[Callable[..., Any], Any] = {}
        self._pending: Dict[int, Any] = {}  # id → ObjectRef of the tasks not yet finished
        self._lock = threading.Lock()
        self._shutdown = False

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> "Future[Any]":
        """Runs ``fn(*args, **kwargs)`` as a Ray task; returns its future."""
        with self._lock:
            if self._shutdown:
                raise RuntimeError("cannot schedule new futures after shutdown")
            remote = self._remote.get(fn)
            if remote is None:
                decorate = self._ray.remote(**self._options) if self._options else self._ray.remote
                remote = decorate(fn)
                self._remote[fn] = remote
            ref = remote.remote(*args, **kwargs)
            self._pending[id(ref)] = ref
        out: "Future[Any]" = Future()
        out.set_running_or_notify_cancel()
        ref.future().add_done_callback(lambda done: self._settle(ref, done, out))
        return out

    def _settle(self, ref: Any, done: "Future[Any]", out: "Future[Any]") -> None:
        with self._lock:
            self._pending.pop(id(ref), None)
        err = done.exception()
        if err is None:
            out.set_result(done.result())
            return
        cause = getattr(err, "cause", None)
        if isinstance(err, self._ray.exceptions.RayTaskError) and isinstance(cause, Exception):
            err = cause
        out.set_exception(err)

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        """No new tasks; ``cancel_futures`` cancels the unfinished ones, ``wait`` waits for the
        rest. The Ray connection stays open."""
        with self._lock:
            self._shutdown = True
            refs = list(self._pending.values())
        if cancel_futures:
            for ref in refs:
                self._ray.cancel(ref)
        if wait and refs:
            self._ray.wait(refs, num_returns=len(refs))


def _as_executor(executor: Any) -> Any:
    """A Dask ``distributed.Client`` becomes its executor with ``pure=False``: Dask otherwise keys
    a task by its function and arguments, so resubmitting a failed point would hand back the same
    failed future instead of running it again."""
    get_executor = getattr(executor, "get_executor", None)
    if type(executor).__module__.split(".")[0] == "distributed" and callable(get_executor):
        return get_executor(pure=False)
    return executor


def _passive_json(scenario: Scenario) -> Optional[str]:
    if scenario.control is None:
        return None
    data = scenario.to_dict()
    data["control"] = None
    return Scenario.from_dict(data).to_json()


def run_study(
    base: Scenario,
    points: Sequence[Mapping[str, Any]],
    *,
    executor: Optional[Executor] = None,
    retries: int = 0,
    baseline: bool = True,
    progress: Optional[Callable[[int, int], object]] = None,
) -> StudyTable:
    """Runs ``base`` changed by each point on ``executor`` (default: a local
    :class:`~concurrent.futures.ProcessPoolExecutor`, one process per core) and returns one row
    per point. ``executor`` only needs ``submit(fn, *args)`` returning futures with
    ``result()`` — a Dask ``distributed.Client`` works as is, Ray through :class:`RayExecutor`.
    ``baseline``: run each distinct passive version of the controlled points once and add the SD
    reduction. ``progress(done, total)`` is called as runs finish."""
    if retries < 0:
        raise invalid("retries", f"{retries}: must be >= 0")
    rows: List[Dict[str, Any]] = []
    jobs: Dict[str, Optional[str]] = {}
    point_jobs: List[Tuple[Optional[str], Optional[str]]] = []
    for point in points:
        row: Dict[str, Any] = dict(point)
        try:
            scenario = with_fields(base, point)
        except DpcsError as e:
            row.update(_error_columns(e), attempts=0)
            rows.append(row)
            point_jobs.append((None, None))
            continue
        # Study runs write no run logs: many runs would share the base's one path.
        data = scenario.to_dict()
        data["recording"]["mcap"] = None
        scenario = Scenario.from_dict(data)
        own = scenario.to_json()
        passive = _passive_json(scenario) if baseline else None
        jobs.setdefault(own, None)
        if passive is not None:
            jobs.setdefault(passive, None)
        rows.append(row)
        point_jobs.append((own, passive))

    owned = executor is None
    pool: Any = (
        ProcessPoolExecutor(max_workers=os.cpu_count() or 1) if owned else _as_executor(executor)
    )
    outcomes: Dict[str, Dict[str, Any]] = {}
    try:
        futures = {key: pool.submit(evaluate, key) for key in jobs}
        attempts = {key: 1 for key in jobs}
        total, done = len(futures), 0
        pending = dict(futures)
        while pending:
            for key, fut in list(pending.items()):
                try:
                    out = fut.result()
                    outcomes[key] = {"ok": True, "error": None, **out}
                except Exception as e:  # noqa: BLE001 - recorded in the row, never dropped
                    # Bad input fails the same way every time: only run faults are retried.
                    if attempts[key] <= retries and not isinstance(e, InputError):
                        attempts[key] += 1
                        pending[key] = pool.submit(evaluate, key)
                        continue
                    outcomes[key] = _error_columns(e)
                outcomes[key]["attempts"] = attempts[key]
                del pending[key]
                done += 1
                if progress is not None:
                    progress(done, total)
    finally:
        if owned:
            pool.shutdown()

    for row, (own, passive) in zip(rows, point_jobs):
        if own is None:
            continue
        row.update(outcomes[own])
        if passive is None:
            continue
        base_row = outcomes[passive]
        if not base_row.get("ok"):
            row["baseline_error"] = base_row.get("error")
            continue
        i = 0
        while f"p{i}_std_n" in row and f"p{i}_std_n" in base_row:
            row[f"p{i}_sd_reduction_pct"] = 100.0 * (
                1.0 - row[f"p{i}_std_n"] / base_row[f"p{i}_std_n"]
            )
            i += 1
    return StudyTable(rows)
