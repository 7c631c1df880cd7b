"""Shared fixtures for the core test suite: a fresh CPU/f64 Taichi runtime per test."""
import os

os.environ["TI_SKIP_VERSION_CHECK"] = "ON"

import pytest  # noqa: E402


@pytest.fixture
def ti_cpu():
    """ti.init(cpu, f64) for one test. Taichi aborts if a field of an old runtime is touched after a reset,
    so every test that builds fields takes this fixture and builds its own."""
    from tisph.sph.solver import init_taichi

    init_taichi("cpu", "f64")
    yield
