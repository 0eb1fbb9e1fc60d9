"""``backend="auto"`` on the CPU: the runtime measured fastest on this machine.

Which CPU runtime is fastest depends on the CPU (OpenVINO led on an Intel laptop and on an
AMD EPYC by different margins; LiteRT's XNNPACK is strong on ARM), so the choice is a
measurement, never a guess from the CPU's name. On the first start of a model pair (and
whenever a runtime version, the model files, the thread count or the CPU change) every
CPU runtime that loads here runs the landmark and palm models on the same fixed input,
interleaved (each round calls every runtime in turn, so all see the same load), for
:data:`MEASURE_S` seconds. The runtime with the fastest landmark model wins: it is what
every tracked frame runs (the palm detector runs only while a hand is missing). The
palm model's time is kept and printed beside it.

The choice is kept in ``<user cache>/backend-choice.json``, beside the IR cache
(:mod:`app.perception.ir_cache`), one entry per :class:`ChoiceKey`; later starts read it.
An unreadable file is reported and measured again. ``--backend NAME`` bypasses it.
"""

from __future__ import annotations

import hashlib
import json
import os
import platform
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any

import numpy as np

from app.errors import HandsFreeError, ModelError
from app.perception.runtime import ModelRunner
from app.perception.weights import cache_root, model_file_name, model_path, sha256_of

CPU_BACKENDS = ("openvino", "litert", "torch")
"""The CPU runtimes ``auto`` measures, when they load."""

MEASURE_S = 3.0
"""Seconds of interleaved model calls on a first start."""

MIN_ROUNDS = 5
"""Measured rounds at least, however long they take."""

WARMUP_ROUNDS = 2

CHOICE_FILE = "backend-choice.json"

FORMAT = 1
"""Version of the choice file's layout."""

_PACKAGES = {"openvino": "openvino", "litert": "ai-edge-litert", "torch": "torch"}


@dataclass(frozen=True)
class BackendTiming:
    """One runtime's medians over the measured rounds, in [ms].

    landmark_ms: the landmark model at batch 1 (what a tracked frame runs).
    palm_ms: the palm detector (what a frame without a tracked hand runs too).
    """

    backend: str
    landmark_ms: float
    palm_ms: float


@dataclass(frozen=True)
class ChoiceKey:
    """What a choice was measured for: a change of any of these measures again.

    model: ``"full"`` or ``"lite"``; model_sha256: of the landmark and palm files;
    runtimes: package versions of the runtimes that loaded; num_threads: per runtime;
    cpu: the CPU's model name (not used to choose, only so that a cache copied to another
    machine is measured there again).
    """

    model: str
    model_sha256: tuple[str, str]
    runtimes: tuple[tuple[str, str], ...]
    num_threads: int
    cpu: str

    @property
    def entry_id(self) -> str:
        text = json.dumps(asdict(self), sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:16]


@dataclass(frozen=True)
class BackendChoice:
    """The runtime ``auto`` runs, and the measurement behind it.

    measured_now: True on the start that measured it, False when read from the file.
    load: the 1-minute load average when it was measured.
    """

    backend: str
    timings: tuple[BackendTiming, ...]
    measured_now: bool
    load: float
    path: Path

    def message(self) -> str:
        """One line for the start-up log, e.g. ``perception: openvino chosen on this CPU:
        landmark model 5.46 ms (palm 5.84 ms) vs litert 5.87 ms (6.36 ms)``."""
        best = next(t for t in self.timings if t.backend == self.backend)
        others = ", ".join(f"{t.backend} {t.landmark_ms:.2f} ms ({t.palm_ms:.2f} ms)"
                           for t in self.timings if t.backend != self.backend)
        when = "measured now" if self.measured_now else f"as measured before, kept in {self.path}"
        return (f"perception: {self.backend} chosen on this CPU: landmark model "
                f"{best.landmark_ms:.2f} ms (palm {best.palm_ms:.2f} ms)"
                + (f" vs {others}" if others else "")
                + f"; {when} at load {self.load:.2f}; --backend NAME overrides")


def pick(timings: Sequence[BackendTiming]) -> BackendTiming:
    """The fastest landmark model (the palm model breaks a tie)."""
    if not timings:
        raise ModelError("no CPU runtime could be loaded to choose from; install openvino "
                         "or ai-edge-litert, or run with --backend torch")
    return min(timings, key=lambda t: (t.landmark_ms, t.palm_ms))


def cpu_name() -> str:
    """The CPU's model name (``/proc/cpuinfo``; else what :mod:`platform` says)."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.lower().startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def runtime_versions(backends: Sequence[str] = CPU_BACKENDS) -> tuple[tuple[str, str], ...]:
    """(backend, package version) of each backend whose package is installed."""
    found = []
    for backend in backends:
        try:
            found.append((backend, version(_PACKAGES[backend])))
        except PackageNotFoundError:
            continue
    return tuple(found)


def make_key(model: str, num_threads: int) -> ChoiceKey:
    """The key of ``model`` (``"full"``/``"lite"``) on this machine and its runtimes."""
    shas = tuple(sha256_of(model_path(model_file_name(kind, model)))
                 for kind in ("landmark", "palm"))
    return ChoiceKey(model, (shas[0], shas[1]), runtime_versions(), int(num_threads),
                     cpu_name())


Runners = tuple[ModelRunner, ModelRunner]
"""(landmark runner, palm runner) of one backend."""


def time_runners(runners: dict[str, Runners], inputs: tuple[np.ndarray, np.ndarray],
                 budget_s: float = MEASURE_S,
                 clock: Callable[[], float] = time.perf_counter) -> list[BackendTiming]:
    """Per backend, the median landmark and palm call in [ms], interleaved rounds.

    inputs: (landmark batch, palm batch), each (1, H, W, 3) float32.
    Runs :data:`WARMUP_ROUNDS` unmeasured rounds, then rounds until ``budget_s`` has
    passed and at least :data:`MIN_ROUNDS` were measured.
    """
    samples: dict[str, tuple[list[float], list[float]]] = {b: ([], []) for b in runners}
    start = clock()
    rounds = 0
    while rounds < WARMUP_ROUNDS + MIN_ROUNDS or clock() - start < budget_s:
        for backend, pair in runners.items():
            for model_index, runner in enumerate(pair):
                t = clock()
                runner(inputs[model_index])
                if rounds >= WARMUP_ROUNDS:
                    samples[backend][model_index].append((clock() - t) * 1e3)
        rounds += 1
    return [BackendTiming(b, float(np.median(lm)), float(np.median(palm)))
            for b, (lm, palm) in samples.items()]


def fixed_inputs(landmark_hw: tuple[int, int], palm_hw: tuple[int, int]
                 ) -> tuple[np.ndarray, np.ndarray]:
    """One fixed image per model in [0, 1] (these networks cost the same for any pixels)."""
    rng = np.random.default_rng(26)
    return (rng.random((1, *landmark_hw, 3), dtype=np.float32),
            rng.random((1, *palm_hw, 3), dtype=np.float32))


def measure_backends(model: str, num_threads: int | None,
                     log: Callable[[str], None]) -> list[BackendTiming]:
    """Load every CPU runtime that loads here and time its two models (:func:`time_runners`)."""
    from app.perception.runtime import load_runner

    runners: dict[str, Runners] = {}
    for backend in CPU_BACKENDS:
        try:
            runners[backend] = (
                load_runner(model_file_name("landmark", model), backend, "cpu", num_threads),
                load_runner(model_file_name("palm", model), backend, "cpu", num_threads))
        except (HandsFreeError, ImportError, RuntimeError) as exc:
            log(f"perception: {backend} not measured, it does not load here ({exc})")
    if not runners:
        return []
    landmark, palm = next(iter(runners.values()))
    hw = (landmark.input_hw, palm.input_hw)
    log(f"perception: timing {', '.join(runners)} on this CPU for {MEASURE_S:.0f} s "
        "(once per model, runtime version and thread count)…")
    return time_runners(runners, fixed_inputs(*hw), MEASURE_S)


Measure = Callable[[str, "int | None", Callable[[str], None]], list[BackendTiming]]


def choice_path(root: Path | None = None) -> Path:
    """The choice file: beside the IR cache in the user cache."""
    return (root or cache_root()) / CHOICE_FILE


def _read_entries(path: Path, log: Callable[[str], None]) -> dict[str, Any]:
    if not path.exists():
        return {}
    try:
        data = json.loads(path.read_text())
        if data.get("format") != FORMAT or not isinstance(data.get("entries"), dict):
            raise ValueError("unknown layout")
        return dict(data["entries"])
    except (OSError, ValueError, AttributeError) as exc:
        log(f"perception: {path} is unreadable ({exc.__class__.__name__}: {exc}); "
            "measuring the CPU runtimes again")
        return {}


def _from_entry(entry: Any, key: ChoiceKey, path: Path) -> BackendChoice | None:
    """The choice an entry holds, or None when it does not fit ``key`` or is malformed."""
    try:
        if entry["key"] != json.loads(json.dumps(asdict(key))):
            return None
        timings = tuple(BackendTiming(str(t["backend"]), float(t["landmark_ms"]),
                                      float(t["palm_ms"])) for t in entry["timings"])
        backend = str(entry["backend"])
        if backend not in CPU_BACKENDS or backend not in {t.backend for t in timings}:
            return None
        return BackendChoice(backend, timings, False, float(entry["load"]), path)
    except (KeyError, TypeError, ValueError):
        return None


def _write_entries(path: Path, entries: dict[str, Any]) -> None:
    """Replace the file atomically (a reader sees the old file or the new one)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        with os.fdopen(fd, "w") as f:
            json.dump({"format": FORMAT, "entries": entries}, f, indent=1)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _load_average() -> float:
    try:
        return os.getloadavg()[0]
    except (AttributeError, OSError):  # not on every platform
        return float("nan")


def _stderr(message: str) -> None:
    print(message, file=sys.stderr, flush=True)


def choose_cpu_backend(model: str, num_threads: int | None = None,
                       root: Path | None = None, measure: Measure = measure_backends,
                       log: Callable[[str], None] = _stderr,
                       load: Callable[[], float] | None = None) -> BackendChoice:
    """The CPU runtime for ``model``: read from the choice file, else measured and kept.

    num_threads: the runtimes' threads (default: the cores this process may use).
    root: folder of the choice file (default: the user cache).
    measure: ``(model, num_threads, log) → [BackendTiming]`` (tests inject timings).
    load: the 1-minute load average now (default: the system's; NaN where it has none).
    Logs :meth:`BackendChoice.message` either way.
    """
    from app.perception.openvino_runner import default_threads

    threads = default_threads() if num_threads is None else int(num_threads)
    key = make_key(model, threads)
    path = choice_path(root)
    entries = _read_entries(path, log)
    choice = _from_entry(entries.get(key.entry_id), key, path)
    if choice is None:
        load = load or _load_average
        before = load()
        timings = measure(model, num_threads, log)
        best = pick(timings)
        choice = BackendChoice(best.backend, tuple(timings), True, max(before, load()), path)
        entries[key.entry_id] = {
            "key": asdict(key), "backend": choice.backend, "load": choice.load,
            "measured_at": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
            "timings": [asdict(t) for t in timings]}
        try:
            _write_entries(path, entries)
        except OSError as exc:
            log(f"perception: the choice could not be kept in {path} ({exc}); the next "
                "start measures again")
    log(choice.message())
    return choice
