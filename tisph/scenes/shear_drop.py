"""A drop of radius R (phase 1) at the centre of the shear box (paper IV.A, Figs. 1-8), clean or with surfactant.

Units R = 1, G = 1, rho_bulk = 1. (P12): Re = rho G R^2/eta -> eta_bulk = 1/Re; Ca = G eta R/alpha ->
alpha = eta_bulk/Ca; G = 2 u_inf/Lz -> u_inf = Lz/2. lambda = eta_drop/eta_bulk (viscosity_ratio).
(P15): Pe_s = G R^2 / D_s -> D_s = 1/Pe_s. With surfactant, Ca uses alpha(Gamma0).
half_y (3D): only y >= 0 is simulated, with symmetry planes at y = 0 and y = Ly/2 (the drop is symmetric).
"""
import numpy as np

from tisph.analysis import regime
from tisph.model.params import InputError, Param
from tisph.model.setup import FLUID, Phase, Setup
from tisph.scenes.base import (
    Y_BOUNDARY,
    Scene,
    box_bounds,
    check_resolution,
    fill_box,
    lattice_count,
    shear_box_axes,
    wall_layer_count,
    with_numerics,
)
from tisph.scenes.drops import drop_columns
from tisph.scenes.surfactant_params import SOLUBLE_PARAMS, SURFACTANT_PARAMS, surfactant_model

DROP_PARAMS = (
    Param("Ca", 0.2, "-", "capillary number G eta R / alpha (P12)", 0.01, 5.0, live=True),
    Param("Re", 1.0, "-", "Reynolds number rho G R^2 / eta (P12)", 0.01, 100.0, live=True),
    Param("viscosity_ratio", 1.0, "-", "lambda = eta_drop / eta_bulk", 0.01, 100.0),
    Param("density_ratio", 1.0, "-", "rho_drop / rho_bulk", 0.001, 1000.0),
)


class ShearDrop(Scene):
    name = "shear_drop"
    help = "drop in simple shear flow between moving walls (paper Figs. 1-3)"
    default_res = 10
    default_t_end = 10.0
    params = with_numerics(
        *DROP_PARAMS,
        # lower bounds 2.5 R: the drop (diameter 2R) plus room for the flow around it
        Param("Lx", 8.0, "R", "box length along x (periodic)", 2.5, 100.0),
        Param("Ly", 4.0, "R", "box length along y (3D, symmetry planes)", 2.5, 100.0),
        Param("Lz", 4.0, "R", "wall distance", 2.5, 100.0),
        Y_BOUNDARY,
        Param("half_y", False, "-", "3D: simulate y >= 0 only, mirrored at y = 0 (needs y_boundary = mirror)"),
        Param("initial_flow", "rest", "-", "fluid velocity at t = 0: at rest (the walls start impulsively; the "
              "Couette profile then takes ~Lz^2/(pi^2 nu) to develop) or the steady linear profile v_x = G z",
              choices=("rest", "linear")),
        *SURFACTANT_PARAMS,
        *SOLUBLE_PARAMS,
    )

    def box(self, values, dim):
        """(lo, hi, axes) of the shear box; a half box (half_y, 3D) from y = 0."""
        lo, hi = box_bounds(values, dim)
        if values["half_y"] and dim == 3:
            lo[1] = 0.0
        return lo, hi, shear_box_axes(values, dim)

    def check(self, values, dim, res):
        if values["half_y"] and dim == 2:
            raise InputError("parameter 'half_y' = true: allowed in 3D only (a 2D run is the x-z plane, it has no y)")
        if values["half_y"] and values["y_boundary"] != "mirror":
            raise InputError("parameter 'half_y' = true needs 'y_boundary' = mirror")
        lo, hi, axes = self.box(values, dim)
        check_resolution(values, lo, hi, 1.0 / res, periodic_axes=[a for a, m in enumerate(axes) if m == "periodic"])
        surfactant_model(values, 1.0 / values["Re"] / values["Ca"], 1.0 / values["Pe_s"])  # its own checks

    def build(self, values, dim, res):
        self.check(values, dim, res)
        dx = 1.0 / res
        lo, hi, axes = self.box(values, dim)
        x, kind = fill_box(lo, hi, dx, wall_layer_count(values), walls=True)
        phase = ((kind == FLUID) & (np.linalg.norm(x, axis=1) < 1.0)).astype(int)
        eta_b = 1.0 / values["Re"]
        alpha = eta_b / values["Ca"]
        model = surfactant_model(values, alpha, 1.0 / values["Pe_s"])
        alpha_max = model.alpha_hat if model else alpha
        phases = (Phase(1.0, eta_b), Phase(values["density_ratio"], eta_b * values["viscosity_ratio"],
                                             pressure=(dim - 1) * alpha))
        u_inf = values["Lz"] / 2
        v = np.zeros_like(x)
        if values["initial_flow"] == "linear":  # the undisturbed simple shear, G = 1 (walls: the solver's)
            v[kind == FLUID, 0] = x[kind == FLUID, dim - 1]
        return Setup(dim=dim, dx=dx, h_factor=values["h_factor"], kernel=values["kernel"], box_lo=lo, box_hi=hi,
                     axes=axes, x=x, v=v,
                     phase=phase, kind=kind, phases=phases, u_wall=u_inf, alpha=alpha, velocity_scale=u_inf,
                     length_scale=1.0, capillary_pressure=(dim - 1) * alpha_max, surfactant=model)

    def estimate_particles(self, values, dim, res):
        lo, hi, _ = self.box(values, dim)
        return lattice_count(lo, hi, 1.0 / res, wall_layer_count(values))

    def interface_options(self, values):
        surfactant = values["gamma0"] > 0.0  # surfactant_model: None for a clean interface
        return True, surfactant, surfactant and values["soluble_in"] != "none"

    def columns(self, sim, values, snap, previous=None):
        return drop_columns(sim, snap, previous)

    def history_columns(self, rows):
        return {"regime": regime.classify(rows)}

    def metrics(self, sim, values, history):
        last = history[-1]
        out = {k: last[k] for k in ("D", "angle_deg", "D_iface", "n_fragments", "largest_fraction", "n_droplets",
                                    "regime") if k in last}
        out["splits"] = regime.confirmed_splits(history)  # persistent splits of each kind (tisph/analysis/regime.py)
        if "surfactant_mass" in last:
            out["surfactant_mass_rel_drift"] = last["surfactant_mass"] / history[0]["surfactant_mass"] - 1.0
            out["gamma_max"], out["gamma_max_smooth"] = last["gamma_max"], last["gamma_max_smooth"]
            out["surfactant_shed"] = last["surfactant_shed"]
        if "surfactant_total" in last:
            out["surfactant_total_rel_drift"] = last["surfactant_total"] / history[0]["surfactant_total"] - 1.0
        return out
