"""Soluble surfactant on a drop at rest: exchange kinetics and bulk diffusion (sph/soluble.py; docs/equations.md, A).

beta = 0, so alpha stays uniform and no Marangoni flow disturbs the transport; the drop only sits. Units R = 1,
alpha = 1 (La sets the viscosity); the surfactant numbers are those of surfactant_params.py (Bi = k_d in
these units). Two analytic references:
- Well mixed (bulk diffusion much faster than the exchange): the interface mean Gamma = M_s / A and the
  carrier mean C = M_b / V follow the kinetic ODE of the Langmuir exchange with total mass conserved,
    dM_s/dt = A [k_a C (Gamma_inf - Gamma) - k_d Gamma] = -dM_b/dt
  (A: interface area sum A_i, V: carrier volume, their means over the run: A settles by -0.8 % in the first
  steps as the drop's density relaxes), integrated by scipy from the masses at t = 0.
- Bulk diffusion alone (Bi = 0) in the drop, no flux at r = R: C = C_eq (1 + a phi(k r)) with phi = J_0 (2D) or
  j_0 (3D) and phi'(k R) = 0 (k R = 3.8317, the first zero of J_1; 4.4934, the first positive root of
  tan x = x) decays as exp(-D_b k^2 t).
"""
from dataclasses import replace

import numpy as np
from scipy import special
from scipy.integrate import solve_ivp

from tisph.analysis import diagnostics
from tisph.model.params import InputError, Param
from tisph.model.setup import DROP, FLUID
from tisph.model.soluble import CARRIERS
from tisph.model.surfactant import SurfactantModel
from tisph.scenes.base import with_numerics
from tisph.scenes.drops import DropAtRest, rest_params
from tisph.scenes.surfactant_params import SOLUBLE_PARAMS, soluble_model

SOLUBLE = {p.name: p for p in SOLUBLE_PARAMS}

MODE_ROOTS = {2: special.jnp_zeros(0, 1)[0], 3: 4.493409457909064}  # k R with phi'(k R) = 0


def mode_shape(r, dim):
    """phi(k r): J_0 in 2D, the spherical j_0 in 3D, for the first no-flux radial mode of the unit drop."""
    kr = MODE_ROOTS[dim] * np.asarray(r, dtype=float)
    return special.j0(kr) if dim == 2 else special.spherical_jn(0, kr)


def well_mixed_kinetics(model, surface_mass, bulk_mass, area, volume, t):
    """(Gamma(t), C(t)) of the well-mixed Langmuir exchange (module docstring) from the masses at t = 0 on an
    interface of area A and a carrier of volume V, at the times t."""
    def rhs(_, y):
        flux = area * (model.k_a * y[1] / volume * (model.gamma_inf - y[0] / area) - model.k_d * y[0] / area)
        return [flux, -flux]
    sol = solve_ivp(rhs, (0.0, float(np.max(t))), [surface_mass, bulk_mass], t_eval=np.asarray(t, dtype=float),
                    method="LSODA", rtol=1e-10, atol=1e-12)
    return sol.y[0] / area, sol.y[1] / volume


class SolubleDrop(DropAtRest):
    name = "soluble_drop"
    help = "soluble surfactant on a drop at rest: Langmuir exchange kinetics and bulk diffusion (tisph/sph/soluble.py)"
    default_res = 10
    default_t_end = 2.0
    params = with_numerics(
        *rest_params(),
        Param("gamma0", 1.0, "-", "equilibrium (and initial) interface concentration", 0.01, 10.0),
        Param("gamma_inf", 3.0, "-", "Langmuir saturation concentration Gamma_inf", 0.01, 100.0),
        Param("Pe_s", 10.0, "-", "surface Peclet number R^2 G / D_s with G = 1", 0.01, 1e4),
        replace(SOLUBLE["soluble_in"], default="drop", choices=CARRIERS[1:]),
        replace(SOLUBLE["Pe_b"], default=1.0, live=False),
        replace(SOLUBLE["Bi"], live=False),
        SOLUBLE["adsorption_depth"],
        Param("bulk_start", 1.0, "-", "initial C / C_eq (1: equilibrium; the kinetics test starts elsewhere)",
              0.0, 10.0),
        Param("bulk_mode", 0.0, "-", "amplitude a of the first no-flux radial mode of C in the drop", 0.0, 0.9),
    )

    def check(self, values, dim, res):
        if values["bulk_mode"] > 0 and values["soluble_in"] != "drop":
            raise InputError("parameter 'bulk_mode' > 0 needs 'soluble_in' = drop (the mode lives in the drop)")
        super().check(values, dim, res)
        soluble_model(values)  # its own checks

    def build(self, values, dim, res):
        setup = super().build(values, dim, res)  # checks
        d_s = 1.0 / values["Pe_s"]
        setup.surfactant = SurfactantModel(gamma0=values["gamma0"], diffusivity=d_s, normal_diffusivity=d_s,
                                           alpha_hat=setup.alpha, gamma_inf=values["gamma_inf"],
                                           soluble=soluble_model(values))
        c_eq = setup.surfactant.soluble.c_eq
        mode = mode_shape(np.linalg.norm(setup.x, axis=1), dim)
        setup.bulk_init = c_eq * (values["bulk_start"] + values["bulk_mode"] * mode)
        return setup

    def interface_options(self, values):
        return True, True, True

    def columns(self, sim, values, snap, previous=None):
        """bulk_mode_amplitude: least-squares fit C = C_mean (1 + a phi(k r)) over the drop's particles."""
        drop = (snap["kind"] == FLUID) & (snap["phase"] == DROP)
        phi = mode_shape(np.linalg.norm(snap["x"][drop], axis=1), sim.dim)
        w = np.sqrt(snap["vol"][drop])
        basis = np.stack([np.ones_like(phi), phi], axis=1) * w[:, None]
        coef = np.linalg.lstsq(basis, snap["bulk_concentration"][drop] * w, rcond=None)[0]
        return {"bulk_mode_amplitude": float(coef[1] / coef[0]) if coef[0] != 0 else 0.0}

    def metrics(self, sim, values, history):
        """The largest deviation of the interface mean Gamma from the well-mixed ODE and the change the ODE
        predicts, the bulk-mode decay rate against D_b k^2, and the drift of the total surfactant."""
        t = np.array([h["t"] for h in history])
        gamma = np.array([h["gamma_mean"] for h in history])
        model = sim.setup.surfactant.soluble
        area, volume = (float(np.mean([h[k] for h in history[1:]])) for k in ("interface_area", "bulk_volume"))
        ode_gamma, ode_c = well_mixed_kinetics(model, history[0]["surfactant_mass"], history[0]["bulk_mass"],
                                               area, volume, t)
        total = [h["surfactant_total"] for h in history]
        out = {"kinetics_max_error": float(np.max(np.abs(gamma - ode_gamma)[1:])),  # row 0: A before it settles
               "kinetics_change": float(abs(ode_gamma[-1] - ode_gamma[0])),
               "gamma_final": float(gamma[-1]), "gamma_final_ode": float(ode_gamma[-1]),
               "c_final": history[-1]["bulk_c_mean"], "c_final_ode": float(ode_c[-1]),
               "surfactant_total_rel_drift": total[-1] / total[0] - 1.0}
        if values["bulk_mode"] > 0:
            amp = np.array([h["bulk_mode_amplitude"] for h in history])
            exact = model.bulk_diffusivity * MODE_ROOTS[sim.dim] ** 2
            rate = diagnostics.decay_rate(t, amp)
            out |= {"decay_rate": rate, "decay_rate_exact": exact, "decay_rate_rel_error": abs(rate - exact) / exact}
        return out
