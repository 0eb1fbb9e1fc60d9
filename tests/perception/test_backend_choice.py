"""Which runtime ``backend="auto"`` picks: torch on CUDA when a GPU is there; else, for one
model alone, OpenVINO (the tracker's measured CPU choice is ``test_backend_measured.py``).

No GPU is needed: torch's CUDA availability is monkeypatched for the selector only. What
the CUDA branch runs (the torch module itself in float16, not the CPU plan) is built on the
CPU and checked against LiteRT in ``test_convert.py``
(``test_half_precision_module_agrees_within_float16_accuracy``).
"""

from __future__ import annotations

import pytest
import torch

from app.errors import ConfigError
from app.perception.runtime import resolve_backend, resolve_device


@pytest.fixture
def one_gpu(monkeypatch):
    monkeypatch.setattr(torch.cuda, "is_available", lambda: True)
    monkeypatch.setattr(torch.cuda, "device_count", lambda: 1)


@pytest.fixture
def no_gpu(monkeypatch):
    monkeypatch.setattr(torch.cuda, "is_available", lambda: False)
    monkeypatch.setattr(torch.cuda, "device_count", lambda: 0)


def test_auto_picks_torch_on_cuda_when_a_gpu_is_there(one_gpu):
    assert resolve_device("auto") == torch.device("cuda")
    assert resolve_backend("auto", "auto") == "torch"
    assert resolve_backend("auto", "cuda") == "torch"
    assert resolve_backend("auto", "cuda:0") == "torch"
    assert resolve_backend("auto", "cpu") == "openvino"
    with pytest.raises(ConfigError, match="sees 1 CUDA"):
        resolve_backend("auto", "cuda:1")
    for backend in ("openvino", "litert"):
        with pytest.raises(ConfigError, match="CPU only"):
            resolve_backend(backend, "cuda")
    assert resolve_backend("torch", "cuda") == "torch"


def test_auto_picks_openvino_without_a_gpu(no_gpu):
    assert resolve_device("auto") == torch.device("cpu")
    assert resolve_backend("auto", "auto") == "openvino"
    with pytest.raises(ConfigError, match="sees 0 CUDA"):
        resolve_backend("auto", "cuda")



def test_without_a_gpu_driver_auto_is_the_cpu_without_asking_torch(monkeypatch):
    from app.perception import runtime

    def no_asking():
        raise AssertionError("torch was asked although no GPU driver is installed")

    monkeypatch.setattr(runtime, "gpu_driver_present", lambda: False)
    monkeypatch.setattr(torch.cuda, "is_available", no_asking)
    assert runtime.runs_on_cpu("auto") and runtime.runs_on_cpu("cpu")


def test_with_a_gpu_driver_torch_decides(monkeypatch, one_gpu):
    from app.perception import runtime

    monkeypatch.setattr(runtime, "gpu_driver_present", lambda: True)
    assert not runtime.runs_on_cpu("auto") and not runtime.runs_on_cpu("cuda")
    assert runtime.runs_on_cpu("cpu")
