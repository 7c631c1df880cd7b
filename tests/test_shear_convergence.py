"""benchmarks/shear_convergence.py's fit of D(h) = D_inf + C h^p: it recovers a known power law from four
resolutions (with standard errors) and from three (exactly, no error estimate), and Richardson's first-order
extrapolation at p = 1 or 2 is exact for data of that order."""
import sys

import numpy as np
import pytest

from launch import ROOT


@pytest.fixture(scope="module")
def convergence():
    sys.path.insert(0, str(ROOT / "benchmarks"))
    import shear_convergence

    return shear_convergence


@pytest.mark.parametrize("order", [0.8, 1.0, 2.0])
def test_fit_recovers_a_power_law(convergence, order):
    h = 1.0 / np.array([6.0, 8.0, 10.0, 12.0])
    d = 0.33 + 0.2 * h**order
    four = convergence.fit(h, d, np.full(4, 1e-4))
    assert four["order"] == pytest.approx(order, rel=1e-6) and four["D_inf"] == pytest.approx(0.33, abs=1e-8)
    assert four["degrees_of_freedom"] == 1 and four["order_se"] > 0
    three = convergence.fit(h[:3][::-1], d[:3][::-1], np.full(3, 1e-4))  # any order of the rows
    assert three["order"] == pytest.approx(order, rel=1e-6) and three["D_inf_se"] is None


def test_richardson_is_exact_at_its_order(convergence):
    h = 1.0 / np.array([6.0, 8.0, 10.0])
    result = convergence.fit(h, 0.3 + 0.5 * h, np.full(3, 1e-3))
    assert result["richardson_first_order"] == pytest.approx(0.3, abs=1e-12)
    second = convergence.fit(h, 0.3 + 0.5 * h**2, np.full(3, 1e-3))
    assert second["richardson_second_order"] == pytest.approx(0.3, abs=1e-12)
    assert second["richardson_first_order"] < 0.3  # the wrong order extrapolates past the limit


def test_fit_sees_noise(convergence):
    h = 1.0 / np.array([6.0, 8.0, 10.0, 12.0])
    d = 0.33 + 0.2 * h + np.array([0.0, 0.004, -0.004, 0.0])
    assert convergence.fit(h, d, np.full(4, 1e-4))["chi2"] > 10.0  # the misfit shows against tiny errors
