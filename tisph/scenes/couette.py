"""Couette start-up in the shear box without a drop: walls at z = +-Lz/2 start impulsively at +-u_wall.

Analytic start-up (one layer, viscosity nu): with zeta = z + H/2 in [0, H],
  u = -U + 2 U zeta/H + sum_{n even} 4U/(n pi) sin(n pi zeta/H) exp(-nu (n pi/H)^2 t).
Two layers (lower half phase 0 with eta, upper half phase 1 with lambda eta): the steady profile is
piecewise linear with equal shear stress: gamma_0 = 2U/(H/2 (1 + eta_0/eta_1)) below, gamma_1 = eta_0 gamma_0/eta_1.
Units: the reference length is R = 1 as in the drop scenes, shear rate G = 2U/Lz = 1, rho = 1.
"""
import numpy as np

from tisph.model.params import Param
from tisph.model.setup import FLUID, Phase, Setup
from tisph.scenes.base import (
    Y_BOUNDARY,
    Scene,
    box_bounds,
    fill_box,
    shear_box_axes,
    wall_layer_count,
    with_numerics,
)


def startup_profile(z, t, U, H, nu, terms=2000):
    """Exact u_x(z, t) of impulsively started plane Couette flow (Fourier series)."""
    zeta = np.asarray(z) + H / 2
    u = -U + 2 * U * zeta / H
    n = np.arange(2, 2 * terms + 1, 2)[:, None]
    decay = np.exp(-nu * (n * np.pi / H) ** 2 * t)
    return u + np.sum(4 * U / (n * np.pi) * np.sin(n * np.pi * zeta / H) * decay, axis=0)


def layered_profile(z, U, H, eta0, eta1):
    """Exact steady u_x(z) of two layers (eta0 below z = 0, eta1 above)."""
    g0 = 2 * U / (H / 2 * (1 + eta0 / eta1))
    g1 = eta0 * g0 / eta1
    z = np.asarray(z)
    return np.where(z < 0, -U + g0 * (z + H / 2), U - g1 * (H / 2 - z))


class Couette(Scene):
    name = "couette"
    help = "plane Couette start-up between moving walls; two layers with viscosity_ratio != 1"
    default_res = 10
    default_t_end = 2.0
    params = with_numerics(
        Param("Re", 1.0, "-", "Reynolds number rho G R^2 / eta (G = 2 u_wall / Lz = 1)", 0.01, 100.0, live=True),
        Param("viscosity_ratio", 1.0, "-", "eta_upper / eta_lower (two layers when != 1)", 0.01, 100.0),
        Param("Lx", 1.0, "R", "box length along x (periodic)", 0.1, 100.0),
        Param("Ly", 1.0, "R", "box length along y (3D)", 0.1, 100.0),
        Param("Lz", 4.0, "R", "wall distance", 0.2, 100.0),
        Y_BOUNDARY,
    )

    def build(self, values, dim, res):
        self.check(values, dim, res)
        dx = 1.0 / res
        lo, hi = box_bounds(values, dim)
        axes = shear_box_axes(values, dim)
        x, kind = fill_box(lo, hi, dx, wall_layer_count(values), walls=True)
        eta = 1.0 / values["Re"]
        layered = values["viscosity_ratio"] != 1.0
        phase = ((x[:, -1] > 0) & layered).astype(int)
        phases = (Phase(1.0, eta), Phase(1.0, eta * values["viscosity_ratio"])) if layered else (Phase(1.0, eta),)
        u_wall = values["Lz"] / 2  # G = 1
        return Setup(dim=dim, dx=dx, h_factor=values["h_factor"], kernel=values["kernel"], box_lo=lo, box_hi=hi,
                     axes=axes, x=x, phase=phase, kind=kind, phases=phases,
                     u_wall=u_wall, velocity_scale=u_wall, length_scale=values["Lz"])

    def interface_options(self, values):
        return False, False, False  # no drop: no surface tension

    def exact(self, sim, z):
        st = sim.setup
        H, U = st.box_hi[-1] - st.box_lo[-1], float(sim.live[None].u_wall)
        if len(st.phases) == 1:
            return startup_profile(z, sim.t, U, H, st.phases[0].eta / st.phases[0].rho0)
        return layered_profile(z, U, H, st.phases[0].eta, st.phases[1].eta)

    @staticmethod
    def profile_error(snap, exact_fn):
        """Relative L2 error of u_x(z) of the fluid particles against exact_fn(z)."""
        fluid = snap["kind"] == FLUID
        z, u = snap["x"][fluid, -1], snap["v"][fluid, 0]
        ref = exact_fn(z)
        return float(np.sqrt(np.mean((u - ref) ** 2) / np.mean(ref**2)))

    def columns(self, sim, values, snap, previous=None):
        return {"profile_l2_error": self.profile_error(snap, lambda z: self.exact(sim, z))}

    def metrics(self, sim, values, history):
        st = sim.setup
        H, U = st.box_hi[-1] - st.box_lo[-1], float(sim.live[None].u_wall)
        eta1 = st.phases[-1].eta
        snap = sim.snapshot()
        steady = self.profile_error(snap, lambda z: layered_profile(z, U, H, st.phases[0].eta, eta1))
        return {**self.columns(sim, values, snap), "steady_l2_error": steady}
