"""dpcs.ProgressBar: tqdm when installed, else one line rewritten in place on a terminal and
nothing on a stream that is not one."""

from __future__ import annotations

import io
import sys
import types

import pytest

import dpcs
from conftest import short_scenario


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


@pytest.fixture
def no_tqdm(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "tqdm", None)  # `import tqdm` raises ImportError


@pytest.mark.usefixtures("no_tqdm")
def test_without_tqdm_one_line_is_rewritten_in_place_on_a_terminal() -> None:
    out = _Terminal()
    with dpcs.ProgressBar("run", stream=out) as bar:
        for done in (0, 200, 400):
            bar(done, 400)
    text = out.getvalue()
    assert text.count("\n") == 1 and text.endswith("\n")  # one line, ended once
    updates = text.rstrip("\n").split("\r")[1:]
    assert updates == [
        "run   0.0 % (0/400 steps)",
        "run  50.0 % (200/400 steps)",
        "run 100.0 % (400/400 steps)",
    ]
    bar(400, 400)  # after close: nothing more
    assert out.getvalue() == text


@pytest.mark.usefixtures("no_tqdm")
def test_without_tqdm_nothing_is_written_to_a_stream_that_is_not_a_terminal() -> None:
    out = io.StringIO()
    with dpcs.ProgressBar("run", stream=out) as bar:
        bar(200, 400)
        bar(400, 400)
    assert out.getvalue() == ""


def test_with_tqdm_the_bar_is_tqdms(monkeypatch: pytest.MonkeyPatch) -> None:
    made: list = []

    class FakeTqdm:
        def __init__(self, **kwargs: object) -> None:
            self.kwargs, self.n, self.closed = kwargs, 0, False
            made.append(self)

        def update(self, k: int) -> None:
            self.n += k

        def close(self) -> None:
            self.closed = True

    monkeypatch.setitem(sys.modules, "tqdm", types.SimpleNamespace(tqdm=FakeTqdm))
    out = io.StringIO()
    with dpcs.ProgressBar("batch", unit="runs", stream=out) as bar:
        for done in (0, 1, 3):
            bar(done, 3)
    (t,) = made
    assert t.kwargs == {"total": 3, "desc": "batch", "unit": "runs", "file": out}
    assert t.n == 3 and t.closed


@pytest.mark.usefixtures("no_tqdm")
def test_run_with_progress_true_reports_to_a_bar(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    terminal = _Terminal()
    monkeypatch.setattr(sys, "stderr", terminal)
    sim = dpcs.Simulation(short_scenario())
    sim.run(progress=True)
    lines = terminal.getvalue().split("\n")
    assert lines[-1] == "" and len(lines) == 2  # one line, ended
    assert lines[0].split("\r")[-1] == f"run 100.0 % ({sim.n_steps}/{sim.n_steps} steps)"
