"""The default CPU runtime (the torch port exported to OpenVINO): equivalence with LiteRT at
batch 1 and 2, float32 whatever the core's default, and the IR cache (keyed, reused,
rebuilt when corrupt)."""

from __future__ import annotations

import shutil

import numpy as np
import pytest

from app.errors import ConfigError, InvalidInputError, ModelError
from app.perception import HandTracker
from app.perception.ir_cache import ir_cache_dir
from app.perception.openvino_runner import OpenVINORunner
from app.perception.runtime import LiteRTRunner, load_runner, resolve_backend

MODELS = (
    "palm_detection_full.tflite",
    "palm_detection_lite.tflite",
    "hand_landmark_full.tflite",
    "hand_landmark_lite.tflite",
)


def _agree(ours: list[np.ndarray], theirs: list[np.ndarray], what: str) -> None:
    assert len(ours) == len(theirs), what
    for k, (a, b) in enumerate(zip(ours, theirs)):
        assert a.shape == b.shape and a.dtype == np.float32, f"{what} output {k}"
        error, bound = float(np.abs(a - b).max()), 1e-3 * float(np.abs(b).max())
        assert error <= bound, f"{what} output {k}: max |diff| {error:.3g} > {bound:.3g}"


@pytest.mark.parametrize("name", MODELS)
def test_default_runtime_matches_litert_at_batch_1_and_2(name, model_paths):
    runner = load_runner(model_paths[name], device="cpu")
    assert isinstance(runner, OpenVINORunner) and runner.precision == "f32"
    litert = LiteRTRunner(model_paths[name])
    rng = np.random.default_rng(7)
    for batch in (1, 2):
        x = rng.random((batch, *runner.input_hw, 3), dtype=np.float32)
        _agree(runner(x), litert(x), f"{name} batch {batch}")


def test_each_batch_size_runs_its_own_static_model(model_paths, hand_tracker):
    """One hand and two hands in turn must not re-plan one dynamic model on every call:
    each batch size has its own compiled model, ready at start or made on first use."""
    path = model_paths["hand_landmark_lite.tflite"]
    runner = OpenVINORunner(path, batch_sizes=(1, 2))
    assert runner.compiled_batch_sizes == (1, 2)
    litert = LiteRTRunner(path)
    x = np.random.default_rng(13).random((3, 224, 224, 3), dtype=np.float32)
    for batch in (1, 2, 3, 1):
        _agree(runner(x[:batch]), litert(x[:batch]), f"batch {batch}")
    assert runner.compiled_batch_sizes == (1, 2, 3)
    with pytest.raises(ConfigError, match="batch_sizes"):
        OpenVINORunner(path, batch_sizes=(0,))
    assert hand_tracker(2, "openvino")._landmark.compiled_batch_sizes == (1, 2)
    assert hand_tracker(2, "openvino")._palm.compiled_batch_sizes == (1,)


@pytest.fixture
def fresh_cache(tmp_path):
    return tmp_path / "ir"


@pytest.fixture
def cache_holding(model_paths, fresh_cache):
    """``put(name)``: a copy of model ``name``'s entry from the user's IR cache (exported
    there once if missing) placed into ``fresh_cache``, so a test whose subject is not
    the export starts from a good entry without exporting again."""

    def put(name: str) -> None:
        entry = OpenVINORunner(model_paths[name], log=lambda m: None).ir_path.parent
        shutil.copytree(entry, fresh_cache / entry.name)

    return put


HINT = "INFERENCE_PRECISION_HINT"


class PresetCore:
    """A real ``openvino.Core`` whose CPU default precision is ``default`` by configuration,
    as OpenVINO's is on a CPU with bf16 units, so the override is tested on every CPU.

    Its compiled models report the precision they would run in: the compile call's hint,
    else the default (``honours_hint=False``: the default whatever the call asked, a
    plugin that ignores the hint). The inference itself runs on this machine's real core.
    ``hints`` records the hint of each compile call (None when the call set none).
    """

    def __init__(self, default: str = "bf16", honours_hint: bool = True) -> None:
        import openvino as ov

        self._core, self._default, self._honours = ov.Core(), _type(default), honours_hint
        self.hints: list[str | None] = []

    def get_property(self, device: str, name: str):
        return self._default if name == HINT else self._core.get_property(device, name)

    def read_model(self, *args):
        return self._core.read_model(*args)

    def compile_model(self, model, device: str, config: dict | None = None):
        config = dict(config or {})
        asked = config.get(HINT)
        self.hints.append(None if asked is None else str(asked))
        reported = _type(str(asked)) if asked is not None and self._honours else self._default
        return _Reported(self._core.compile_model(model, device, config), reported)


def _type(name: str):
    """OpenVINO's element type named ``name`` ("bf16", "f32")."""
    import openvino as ov

    return getattr(ov.Type, name)


class _Reported:
    """A compiled model that reports ``precision`` as its inference precision."""

    def __init__(self, compiled, precision) -> None:
        self._compiled, self._precision = compiled, precision

    def get_property(self, name: str):
        return self._precision if name == HINT else self._compiled.get_property(name)

    def create_infer_request(self):
        return _ReportedRequest(self._compiled.create_infer_request(), self)


class _ReportedRequest:
    def __init__(self, request, compiled: _Reported) -> None:
        self._request, self._compiled = request, compiled

    def get_compiled_model(self) -> _Reported:
        return self._compiled

    def __getattr__(self, name: str):
        return getattr(self._request, name)


@pytest.mark.slow
def test_a_bf16_default_on_the_core_is_overridden_with_f32(model_paths, fresh_cache,
                                                          cache_holding):
    core = PresetCore("bf16")
    assert core.get_property("CPU", HINT).get_type_name() == "bf16"
    path = model_paths["hand_landmark_lite.tflite"]
    cache_holding("hand_landmark_lite.tflite")  # compiled from the cached IR
    runner = OpenVINORunner(path, cache_root=fresh_cache, core=core, log=lambda m: None)
    assert not runner.built and runner.precision == "f32"
    assert core.hints and all(h == "f32" for h in core.hints), core.hints
    x = np.random.default_rng(8).random((2, 224, 224, 3), dtype=np.float32)
    _agree(runner(x), LiteRTRunner(path)(x), "lite landmark on a bf16-preset core")


@pytest.mark.slow
def test_a_model_compiled_in_bf16_despite_the_hint_is_refused(model_paths, fresh_cache,
                                                              cache_holding):
    cache_holding("palm_detection_lite.tflite")
    with pytest.raises(ModelError, match="in bf16, not f32.*--backend torch"):
        OpenVINORunner(model_paths["palm_detection_lite.tflite"], cache_root=fresh_cache,
                       core=PresetCore("bf16", honours_hint=False), log=lambda m: None)


@pytest.mark.slow
def test_a_bf16_preset_on_this_machines_core_still_runs_f32(model_paths, fresh_cache,
                                                            cache_holding):
    """The real core's own setting: honoured on a CPU with bf16 units, ignored elsewhere;
    either way the runner compiles and reads back f32."""
    import openvino as ov

    core = ov.Core()
    core.set_property("CPU", {HINT: "bf16"})
    cache_holding("palm_detection_lite.tflite")
    runner = OpenVINORunner(model_paths["palm_detection_lite.tflite"], cache_root=fresh_cache,
                            core=core, log=lambda m: None)
    assert runner.precision == "f32"


@pytest.mark.slow
def test_first_start_exports_and_says_so_and_the_next_start_reads_the_cache(
        model_paths, fresh_cache):
    path = model_paths["palm_detection_lite.tflite"]
    messages: list[str] = []
    first = OpenVINORunner(path, cache_root=fresh_cache, log=messages.append)
    assert first.built and first.ir_path.is_file()
    assert first.ir_path.parent.parent == fresh_cache
    assert any("exporting" in m for m in messages)
    assert any(str(first.ir_path.parent) in m for m in messages)
    messages.clear()
    second = OpenVINORunner(path, cache_root=fresh_cache, log=messages.append)
    assert not second.built and messages == []
    assert second.ir_path == first.ir_path
    x = np.random.default_rng(9).random((2, 192, 192, 3), dtype=np.float32)
    for a, b in zip(first(x), second(x)):
        np.testing.assert_array_equal(a, b)


@pytest.mark.slow
def test_the_cache_is_keyed_by_the_model_file(model_paths, fresh_cache, cache_holding,
                                              tmp_path):
    cache_holding("palm_detection_lite.tflite")
    palm = OpenVINORunner(model_paths["palm_detection_lite.tflite"], cache_root=fresh_cache,
                          log=lambda m: None)
    assert not palm.built
    renamed = tmp_path / "palm_detection_lite.tflite"
    shutil.copy(model_paths["palm_detection_full.tflite"], renamed)
    other = OpenVINORunner(renamed, cache_root=fresh_cache, log=lambda m: None)
    assert other.built, "another file of the same name must not read the first one's IR"
    assert other.ir_path != palm.ir_path
    assert len(list(fresh_cache.iterdir())) == 2


@pytest.mark.slow
@pytest.mark.parametrize("damage", ["truncate_bin", "drop_manifest", "garble_xml"])
def test_a_corrupt_cache_entry_is_rebuilt_not_trusted(model_paths, fresh_cache, cache_holding,
                                                      damage):
    path = model_paths["hand_landmark_lite.tflite"]
    cache_holding("hand_landmark_lite.tflite")
    good = OpenVINORunner(path, cache_root=fresh_cache, log=lambda m: None)
    assert not good.built
    folder = good.ir_path.parent
    if damage == "truncate_bin":
        data = (folder / "model.bin").read_bytes()
        (folder / "model.bin").write_bytes(data[: len(data) // 2])
    elif damage == "drop_manifest":
        (folder / "manifest.json").unlink()
    else:
        (folder / "model.xml").write_text("<net>not a model")
    messages: list[str] = []
    again = OpenVINORunner(path, cache_root=fresh_cache, log=messages.append)
    assert again.built
    assert any("corrupt" in m for m in messages)
    x = np.random.default_rng(10).random((1, 224, 224, 3), dtype=np.float32)
    _agree(again(x), LiteRTRunner(path)(x), f"rebuilt after {damage}")
    assert not OpenVINORunner(path, cache_root=fresh_cache, log=lambda m: None).built


def test_the_default_cache_lives_in_the_user_cache_dir(model_paths):
    runner = load_runner(model_paths["palm_detection_full.tflite"], device="cpu")
    assert runner.ir_path.parent.parent == ir_cache_dir()


def test_backend_choice_and_bad_inputs(model_paths):
    assert resolve_backend("auto", "cpu") == "openvino"
    tracker = HandTracker("lite", device="cpu", max_hands=1)
    assert tracker.backend_choice is not None
    assert tracker.backend == tracker.backend_choice.backend
    with pytest.raises(ConfigError, match="CPU only"):
        resolve_backend("openvino", "cuda")
    with pytest.raises(ConfigError, match="num_threads"):
        OpenVINORunner(model_paths["palm_detection_lite.tflite"], num_threads=0)
    runner = OpenVINORunner(model_paths["palm_detection_lite.tflite"], num_threads=1)
    assert runner.num_threads == 1
    with pytest.raises(InvalidInputError, match=r"\(B, 192, 192, 3\)"):
        runner(np.zeros((1, 224, 224, 3), np.float32))
    many = np.random.default_rng(12).random((18, 192, 192, 3), dtype=np.float32)
    in_parts = runner(many)
    assert [o.shape[0] for o in in_parts] == [18, 18]
    for a, b in zip(in_parts, runner(many[16:])):
        np.testing.assert_allclose(a[16:], b, rtol=1e-5, atol=1e-4)


@pytest.mark.slow
def test_an_unwritable_cache_still_runs_and_says_it_did_not_cache(model_paths, tmp_path):
    blocked = tmp_path / "file-not-folder"
    blocked.write_text("")
    messages: list[str] = []
    runner = OpenVINORunner(model_paths["palm_detection_lite.tflite"], cache_root=blocked,
                            log=messages.append)
    assert runner.built and runner.ir_path is None
    assert any("not cached" in m for m in messages)
    assert runner(np.zeros((1, 192, 192, 3), np.float32))[0].shape == (1, 2016, 18)


@pytest.mark.slow
@pytest.mark.parametrize("option, expected", [([], "auto"), (["--backend", "torch"], "torch")])
def test_the_serve_option_picks_the_trackers_runtime(model_paths, testdata, option, expected):
    import cv2

    from app.teleop.stages import LazyTracker
    from app.ui.serve import build_parser, config_from_args

    config = config_from_args(build_parser().parse_args(["--model", "lite", *option]))
    tracker = LazyTracker(config.pipeline)
    image = cv2.imread(str(testdata / "hands" / "four_0c960166-75b0-4c1b-a3cc-2ddbd5a21703.jpg"))
    assert len(tracker.process(image)) == 1
    chosen = tracker._get().backend_choice
    assert tracker._get().backend == (chosen.backend if expected == "auto" else expected)


def test_the_apps_backend_choices_are_the_runtimes():
    from app.config import TRACKER_BACKENDS, PipelineConfig
    from app.perception.runtime import BACKENDS

    assert TRACKER_BACKENDS == BACKENDS
    with pytest.raises(ConfigError, match="valid choices: auto, openvino, torch, litert"):
        PipelineConfig(backend="onnx")
