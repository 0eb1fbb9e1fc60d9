"""``backend="auto"`` on the CPU runs the runtime measured fastest here, kept beside the IR
cache. The timings are injected: no test depends on which runtime wins on this machine."""

from __future__ import annotations

import json

import numpy as np
import pytest

from app.errors import ModelError
from app.perception import HandTracker
from app.perception.backend_choice import (
    CPU_BACKENDS,
    BackendTiming,
    choice_path,
    choose_cpu_backend,
    pick,
    time_runners,
)


class Timings:
    """An injected measurement: what it returns, and how often it was asked."""

    def __init__(self, *timings: BackendTiming) -> None:
        self.timings = list(timings)
        self.calls = 0

    def __call__(self, model, num_threads, log):
        self.calls += 1
        return self.timings


LITERT_FASTER = Timings(BackendTiming("openvino", 6.8, 5.0), BackendTiming("litert", 6.1, 6.4))
OPENVINO_FASTER = Timings(BackendTiming("openvino", 6.1, 5.0), BackendTiming("litert", 6.8, 4.0))


@pytest.mark.parametrize("measured, winner", [(LITERT_FASTER, "litert"),
                                              (OPENVINO_FASTER, "openvino")])
def test_the_fastest_landmark_model_wins_and_the_choice_is_printed(model_paths, tmp_path,
                                                                   measured, winner):
    said: list[str] = []
    choice = choose_cpu_backend("lite", 2, root=tmp_path, measure=measured, log=said.append,
                                load=lambda: 0.5)
    assert choice.backend == winner and choice.measured_now
    loser = "openvino" if winner == "litert" else "litert"
    assert said[-1].startswith(f"perception: {winner} chosen on this CPU: landmark model 6.10 ms")
    assert f"vs {loser} 6.80 ms" in said[-1] and "load 0.50" in said[-1]


def test_the_choice_is_kept_and_measured_again_only_when_something_changes(model_paths,
                                                                           tmp_path,
                                                                           monkeypatch):
    measured = Timings(BackendTiming("openvino", 7.0, 5.0), BackendTiming("litert", 6.0, 6.0))
    first = choose_cpu_backend("lite", 2, root=tmp_path, measure=measured, log=print)
    again = choose_cpu_backend("lite", 2, root=tmp_path, measure=measured, log=print)
    assert measured.calls == 1 and not again.measured_now
    assert (again.backend, again.timings) == (first.backend, first.timings) == (
        "litert", tuple(measured.timings))
    assert choice_path(tmp_path).parent == tmp_path
    # Another thread count, another model, another runtime version: measured again.
    choose_cpu_backend("lite", 1, root=tmp_path, measure=measured, log=print)
    choose_cpu_backend("full", 2, root=tmp_path, measure=measured, log=print)
    assert measured.calls == 3
    from app.perception import backend_choice

    monkeypatch.setattr(backend_choice, "runtime_versions",
                        lambda: (("openvino", "2099.1"), ("litert", "9.9")))
    choose_cpu_backend("lite", 2, root=tmp_path, measure=measured, log=print)
    assert measured.calls == 4


@pytest.mark.parametrize("damage", ["{not json", '{"format": 1, "entries": []}', "[]"])
def test_an_unreadable_choice_file_is_reported_and_measured_again(model_paths, tmp_path,
                                                                  damage):
    choice_path(tmp_path).write_text(damage)
    said: list[str] = []
    choice = choose_cpu_backend("lite", 2, root=tmp_path, measure=OPENVINO_FASTER,
                                log=said.append)
    assert choice.measured_now and "unreadable" in said[0]
    assert json.loads(choice_path(tmp_path).read_text())["format"] == 1


def test_an_entry_naming_an_unknown_runtime_is_not_trusted(model_paths, tmp_path):
    measured = Timings(BackendTiming("openvino", 6.0, 5.0))
    choose_cpu_backend("lite", 2, root=tmp_path, measure=measured, log=print)
    data = json.loads(choice_path(tmp_path).read_text())
    for entry in data["entries"].values():
        entry["backend"] = "onnx"
    choice_path(tmp_path).write_text(json.dumps(data))
    assert choose_cpu_backend("lite", 2, root=tmp_path, measure=measured,
                              log=print).measured_now


def test_nothing_to_choose_from_is_an_error_that_says_what_to_do():
    with pytest.raises(ModelError, match="--backend torch"):
        pick([])


def test_time_runners_interleaves_and_reports_medians_in_ms():
    order: list[str] = []
    now = [0.0]

    def runner(name, cost_s):
        def call(x):
            order.append(name)
            now[0] += cost_s
        return call

    runners = {"a": (runner("a-landmark", 0.004), runner("a-palm", 0.002)),
               "b": (runner("b-landmark", 0.003), runner("b-palm", 0.005))}
    x = np.zeros((1, 4, 4, 3), np.float32)
    timings = time_runners(runners, (x, x), budget_s=1.0, clock=lambda: now[0])
    assert order[:4] == ["a-landmark", "a-palm", "b-landmark", "b-palm"]
    assert [(t.backend, round(t.landmark_ms, 6), round(t.palm_ms, 6)) for t in timings] == [
        ("a", 4.0, 2.0), ("b", 3.0, 5.0)]
    assert pick(timings).backend == "b"
    assert now[0] >= 1.0


@pytest.mark.parametrize("winner", ["litert", "openvino"])
def test_the_tracker_runs_what_auto_chose_and_backend_overrides(model_paths, tmp_path,
                                                                monkeypatch, winner):
    from app.perception import backend_choice

    monkeypatch.setattr(backend_choice, "cache_root", lambda: tmp_path)
    timings = [BackendTiming(b, 1.0 if b == winner else 2.0, 1.0) for b in CPU_BACKENDS]
    choose_cpu_backend("lite", 1, measure=Timings(*timings), log=print)
    tracker = HandTracker("lite", device="cpu", max_hands=1, num_threads=1)
    assert tracker.backend == winner and tracker.backend_choice is not None
    assert not tracker.backend_choice.measured_now
    assert HandTracker("lite", device="cpu", max_hands=1, num_threads=1,
                       backend="torch").backend == "torch"


@pytest.mark.slow
def test_the_real_measurement_times_every_cpu_runtime_that_loads(model_paths, monkeypatch):
    from app.perception import backend_choice

    monkeypatch.setattr(backend_choice, "MEASURE_S", 0.2)
    said: list[str] = []
    timings = backend_choice.measure_backends("lite", 1, said.append)
    assert [t.backend for t in timings] == list(CPU_BACKENDS)
    for t in timings:
        assert 0 < t.landmark_ms < 1e3 and 0 < t.palm_ms < 1e3
    assert any(m.startswith("perception: timing openvino, litert, torch") for m in said)
