"""Small-deformation theory (tisph/analysis/theory.py): Taylor's value, and the wall reflection behind Shapira & Haber's
coefficient, computed from first principles."""
import pytest

from tisph.analysis.theory import (
    C_SHAPIRA_HABER,
    confined_deformation,
    stresslet_factor,
    taylor_deformation,
    wall_strain_coefficient,
)


def test_taylor_and_stresslet_limits():
    assert taylor_deformation(0.2, 1.0) == pytest.approx(0.21875)  # 35/32 Ca at lambda = 1
    assert taylor_deformation(0.2, 1e9) == pytest.approx(0.2 * 19 / 16)
    assert stresslet_factor(0.0) == 1.0 and stresslet_factor(1e9) == pytest.approx(2.5)
    assert confined_deformation(0.2, 1e6) == pytest.approx(0.21875)


def test_wall_reflection_gives_shapira_haber_coefficient_with_the_full_gap():
    """The first reflection of the drop's stresslet between two no-slip walls, computed by Fourier transform,
    adds 0.71245 K (R/h)^3 to the strain at the drop (h the centre-to-wall distance) = 5.6996 K (R/H)^3 with
    the full gap H = 2h: Shapira & Haber's C_s belongs to the gap, so at Lz = 4R, lambda = 1 the correction is
    1 + 5.6996 * 1.75 / 64 = 1.156; the form also quoted, C_s (1 + 2.5 lambda)/(2 (1 + lambda)) (R/h)^3, would
    give 1 + 5.6996 * 0.875 / 8 = 1.62. The quadrature is converged: a finer one agrees to 1e-7."""
    c = wall_strain_coefficient()
    assert 8 * c == pytest.approx(C_SHAPIRA_HABER, rel=2e-5)
    assert wall_strain_coefficient(nodes=600, angles=128, k_max=70.0) == pytest.approx(c, rel=1e-7)
    assert confined_deformation(0.2, 4.0) / taylor_deformation(0.2) == pytest.approx(1.1559, rel=1e-4)
