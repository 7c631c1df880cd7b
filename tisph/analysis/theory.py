"""Small-deformation theory of a drop in simple shear (docs/equations.md, P13 and SH).

- Unbounded, first order in Ca (P13; Taylor 1934): D_T = Ca (19 lambda + 16) / (16 lambda + 16); in 2D the
  first-order result is D = Ca for every lambda.
- Between two no-slip walls, drop midway (SH; Shapira & Haber 1990, Int. J. Multiphase Flow 16, 305):
  D = D_T [1 + C_s K (R/H)^3], K = (1 + 2.5 lambda)/(1 + lambda), C_s = 5.6996, H the gap between the walls.
  Where the walls enter: the drop's far field is the stresslet u' = -K R^3 G (x z) x / r^5; the walls reflect
  it as a Stokes flow u_R with u_R = -u' on z = +-H/2, and the reflected strain at the drop adds to the
  imposed one, so D grows by the ratio of the two. `wall_strain_coefficient` computes that ratio from the
  Fourier transform of the wall data (a check of which distance the coefficient belongs to: 5.6996 with the
  full gap H, i.e. 0.71245 with the centre-to-wall distance H/2; tests/test_theory.py).
"""
import numpy as np
from numpy.polynomial.legendre import leggauss

C_SHAPIRA_HABER = 5.6996


def taylor_deformation(ca, viscosity_ratio=1.0):
    """(P13) D_T = Ca (19 lambda + 16) / (16 lambda + 16)."""
    lam = viscosity_ratio
    return ca * (19 * lam + 16) / (16 * lam + 16)


def stresslet_factor(viscosity_ratio=1.0):
    """K = (1 + 2.5 lambda)/(1 + lambda): 1 for a bubble, 2.5 for a rigid sphere."""
    return (1 + 2.5 * viscosity_ratio) / (1 + viscosity_ratio)


def confined_deformation(ca, gap, viscosity_ratio=1.0):
    """(SH) D = D_T [1 + C_s K (R/H)^3] for a drop of radius R = 1 midway between walls a gap H apart."""
    return taylor_deformation(ca, viscosity_ratio) * (1 + C_SHAPIRA_HABER * stresslet_factor(viscosity_ratio)
                                                      / np.asarray(gap, float) ** 3)


def _wall_modes(kx, ky, half_gap):
    """The reflected flow's strain (d_z u_x + d_x u_z) at the origin per Fourier mode (kx, ky), for walls at
    z = +-half_gap, stresslet u' = -(x z) x / r^5 (K R^3 G = 1), viscosity 1.

    Per mode the Stokes solution is p = P1 e^{kz} + P2 e^{-kz}, u = +-z grad p / (2k) for the two pressure
    parts plus the harmonic a e^{kz} + b e^{-kz} per component: eight unknowns, six wall conditions u = -u'
    and two of continuity. The wall data's transform follows from that of (rho^2 + h^2)^(-5/2),
    (2 pi / 3)(1 + k h) e^{-k h} / h^3, by differentiation in k (x f <-> i d/dkx F)."""
    h = half_gap
    k = np.hypot(kx, ky)
    c = 2 * np.pi / 3 / h**3
    f1 = -c * k * h * h * np.exp(-k * h)  # dF/dk
    f2 = c * (k * h**3 - h * h) * np.exp(-k * h)  # d2F/dk2
    fx = f1 * kx / k
    fxx = f2 * kx**2 / k**2 + f1 * (1 / k - kx**2 / k**3)
    fxy = f2 * kx * ky / k**2 - f1 * kx * ky / k**3
    n = len(k)
    a = np.zeros((n, 8, 8), complex)
    b = np.zeros((n, 8), complex)

    def velocity_rows(z, deriv):
        """Rows of (u_x, u_y, u_z) (deriv = 0) or of their z-derivatives (deriv = 1) at height z."""
        ep, em = np.exp(k * z), np.exp(-k * z)
        rows = np.zeros((n, 3, 8), complex)
        for comp, kc in ((0, 1j * kx), (1, 1j * ky)):
            if deriv:
                rows[:, comp, 0] = kc * (1 + k * z) * ep / (2 * k)
                rows[:, comp, 1] = -kc * (1 - k * z) * em / (2 * k)
                rows[:, comp, 2 + 2 * comp], rows[:, comp, 3 + 2 * comp] = k * ep, -k * em
            else:
                rows[:, comp, 0] = kc * z * ep / (2 * k)
                rows[:, comp, 1] = -kc * z * em / (2 * k)
                rows[:, comp, 2 + 2 * comp], rows[:, comp, 3 + 2 * comp] = ep, em
        if deriv:
            rows[:, 2, 0], rows[:, 2, 1] = (1 + k * z) * ep / 2, (1 - k * z) * em / 2
            rows[:, 2, 6], rows[:, 2, 7] = k * ep, -k * em
        else:
            rows[:, 2, 0], rows[:, 2, 1] = z * ep / 2, z * em / 2
            rows[:, 2, 6], rows[:, 2, 7] = ep, em
        return rows

    a[:, 0:3] = velocity_rows(h, 0)
    a[:, 3:6] = velocity_rows(-h, 0)
    a[:, 6, 0], a[:, 6, 2], a[:, 6, 4], a[:, 6, 6] = 0.5, 1j * kx, 1j * ky, k  # continuity, e^{kz} part
    a[:, 7, 1], a[:, 7, 3], a[:, 7, 5], a[:, 7, 7] = 0.5, 1j * kx, 1j * ky, -k  # continuity, e^{-kz} part
    b[:, 0:3] = h * np.stack([-fxx, -fxy, 1j * h * fx], axis=1)  # -u' at z = +h
    b[:, 3:6] = h * np.stack([fxx, fxy, 1j * h * fx], axis=1)  # -u' at z = -h
    sol = np.linalg.solve(a, b[..., None])[..., 0]
    du = np.einsum("nij,nj->ni", velocity_rows(np.zeros(1), 1), sol)
    u = np.einsum("nij,nj->ni", velocity_rows(np.zeros(1), 0), sol)
    return du[:, 0] + 1j * kx * u[:, 2]


def wall_strain_coefficient(nodes=400, angles=96, k_max=50.0):
    """The reflected strain at the drop over the imposed strain, per K (R / (H/2))^3 (H/2 = 1): the inverse
    Fourier transform at the origin of `_wall_modes` (Gauss-Legendre in k on [0, k_max], uniform in angle).
    Multiply by 8 for the coefficient per K (R/H)^3."""
    x, w = leggauss(nodes)
    k, wk = (x + 1) / 2 * k_max, w / 2 * k_max
    theta = np.arange(angles) * 2 * np.pi / angles
    kk, tt = np.meshgrid(k, theta, indexing="ij")
    modes = _wall_modes((kk * np.cos(tt)).ravel(), (kk * np.sin(tt)).ravel(), 1.0).reshape(kk.shape)
    total = np.sum(wk * k * modes.sum(axis=1)) * (2 * np.pi / angles)
    return float(total.real / (2 * np.pi) ** 2)
