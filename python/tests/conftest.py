"""Shared fixtures: one short passage run once per session (the heavy part of the suite)."""

from __future__ import annotations

import signal
from collections.abc import Iterator

import pytest

import dpcs


def short_scenario(analysed_spans: int = 4, **changes: object) -> dpcs.Scenario:
    """The default set-up on a 12-span catenary, the middle 4 analysed, at 360 km/h (3.8 s
    simulated)."""
    base: dict = dict(
        catenary=dpcs.Catenary(n_spans=12),
        passage=dpcs.Passage(analysed_spans=analysed_spans),
        speed_kmh=360.0,
    )
    base.update(changes)
    return dpcs.Scenario(**base)


@pytest.fixture(scope="session")
def short_sim() -> dpcs.Simulation:
    sim = dpcs.Simulation(short_scenario())
    sim.run()
    return sim


@pytest.fixture(scope="session")
def short_result(short_sim: dpcs.Simulation) -> dpcs.SimulationResult:
    return short_sim.result()


@pytest.fixture
def python_sigint() -> Iterator[None]:
    """Python's own SIGINT handler for the test: a process started in the background by a
    shell without job control inherits SIGINT ignored, and Python then installs no handler, so
    a Ctrl-C test would see nothing (measured: the three Ctrl-C tests fail under `( … & )`)."""
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
