"""Surface diffusion of insoluble surfactant on a drop at rest (paper P6, P11; docs/equations.md, A).

Gamma = Gamma0 + A cos(k theta) on a circle (2D) or Gamma0 + A P_l(cos theta) on a sphere (3D, axisymmetric
about x) decays as exp(-k^2 D_s t / R^2) or exp(-l (l + 1) D_s t / R^2). beta = 0: alpha stays uniform, so
no Marangoni flow disturbs the pure diffusion. Time unit: D_s = 1/Pe_s with G = R = 1.
"""
import numpy as np

from tisph.analysis import diagnostics
from tisph.model.params import Param
from tisph.model.setup import FLUID
from tisph.model.surfactant import SurfactantModel
from tisph.scenes.base import with_numerics
from tisph.scenes.drops import DropAtRest, rest_params


def mode_shape(x, mode: int) -> np.ndarray:
    """cos(k theta) in the x-z plane (2D) or P_l(cos theta) about the x axis (3D)."""
    r = np.linalg.norm(x, axis=1)
    if x.shape[1] == 2:
        return np.cos(mode * np.arctan2(x[:, 1], x[:, 0]))
    cos = np.divide(x[:, 0], r, out=np.ones_like(r), where=r > 0)
    return np.polynomial.legendre.legval(cos, [0] * mode + [1])


class SurfactantDiffusion(DropAtRest):
    name = "surfactant_diffusion"
    help = "decay of a surfactant mode on a drop at rest (surface diffusion, P11)"
    default_res = 20
    default_t_end = 0.5
    params = with_numerics(
        *rest_params(),
        Param("Pe_s", 1.0, "-", "surface Peclet number R^2 G / D_s with G = 1 (D_s = 1/Pe_s)", 0.01, 1e4),
        Param("mode", 2, "-", "k (2D) or l (3D) of the initial pattern", 1, 8),
        Param("amplitude", 0.2, "-", "initial amplitude A of the pattern", 0.0, 0.9),
        Param("gamma0", 1.0, "-", "mean surfactant concentration", 0.01, 10.0),
        Param("D_n_ratio", 1.0, "-", "normal (band-smoothing) diffusivity D_n / D_s", 0.0, 10.0),
    )

    def build(self, values, dim, res):
        setup = super().build(values, dim, res)
        d_s = 1.0 / values["Pe_s"]
        setup.surfactant = SurfactantModel(gamma0=values["gamma0"], diffusivity=d_s,
                                           normal_diffusivity=values["D_n_ratio"] * d_s, alpha_hat=setup.alpha)
        setup.gamma_init = values["gamma0"] + values["amplitude"] * mode_shape(setup.x, values["mode"])
        return setup

    def interface_options(self, values):
        return True, True, False

    def decay_rate_exact(self, dim, values):
        k = values["mode"]
        return (k * k if dim == 2 else k * (k + 1)) / values["Pe_s"]

    def columns(self, sim, values, snap, previous=None):
        """Area-weighted least-squares fit mode_mean + mode_amplitude * mode on all interface particles."""
        rim = (snap["kind"] == FLUID) & (snap["has_normal"] == 1)
        f = mode_shape(snap["x"][rim], values["mode"])
        w = snap["area"][rim]
        basis = np.stack([np.ones_like(f), f], axis=1) * np.sqrt(w)[:, None]
        coef = np.linalg.lstsq(basis, snap["gamma"][rim] * np.sqrt(w), rcond=None)[0]
        return {"mode_amplitude": float(coef[1]), "mode_mean": float(coef[0])}

    def metrics(self, sim, values, history):
        t = np.array([h["t"] for h in history])[1:]
        amp = np.array([h["mode_amplitude"] for h in history])[1:]
        rate = diagnostics.decay_rate(t, amp)
        exact = self.decay_rate_exact(sim.dim, values)
        mass = [h["surfactant_mass"] for h in history]
        return {"decay_rate": rate, "decay_rate_exact": exact, "decay_rate_rel_error": abs(rate - exact) / exact,
                "surfactant_mass_rel_drift": mass[-1] / mass[0] - 1.0}
