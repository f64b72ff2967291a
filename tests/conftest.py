"""Shared fixtures: ``mpm_device`` runs a warp-mpm test on the CPU and, where one is
present, on the first CUDA device (the same kernels; skipped on CPU-only machines)."""

from __future__ import annotations

import functools

import pytest


@functools.cache
def _cuda_count() -> int:
    try:
        from tpadsl_warp_mpm.solver import init_warp
    except ImportError:
        return 0
    return init_warp().get_cuda_device_count()


@pytest.fixture(params=["cpu", pytest.param("cuda:0", marks=pytest.mark.cuda)])
def mpm_device(request):
    if request.param.startswith("cuda") and _cuda_count() == 0:
        pytest.skip("no CUDA device")
    return request.param
