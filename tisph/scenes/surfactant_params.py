"""Surfactant parameters shared by the drop scenes, and the isotherm they define (paper P14, P15).

Ca is defined with alpha(Gamma0) = alpha0, as in the paper. The linear isotherm alpha = alpha_hat (1 - beta Gamma)
then needs alpha_hat/alpha0 = 1/(1 - beta Gamma0) (paper: beta = 1/3, Gamma0 = 1, alpha_hat = 1.5 alpha0);
an inconsistent pair is rejected. The Langmuir isotherm alpha = alpha_hat [1 + E ln(1 - Gamma/Gamma_inf)] takes
its elasticity E from alpha_hat_ratio, Gamma0 and Gamma_inf.

A soluble surfactant (soluble_in != none; tisph/sph/soluble.py, SB, SX) starts in Langmuir equilibrium: Gamma0 on the
interface, C_eq = Gamma0 / (h_a R) in the carrier phase(s), with the dimensionless numbers (G = R = 1)
  Pe_b = G R^2 / D_b                   bulk Peclet number,
  Bi = k_d / G                         Biot number: desorption rate against the shear rate,
  h_a / R = Gamma0 / (C_eq R)          adsorption depth: the bulk layer that holds the interface's surfactant,
  x = Gamma0 / Gamma_inf               equilibrium coverage (gamma_inf is the saturation of the Langmuir
                                       isotherm too; for the linear one 1/beta is where alpha reaches 0),
so k_d = Bi and k_a = k_d Gamma0 / (C_eq (Gamma_inf - Gamma0)) = Bi h_a / (Gamma_inf - Gamma0); the adsorption
number k_a C_eq / k_d = x / (1 - x) follows.
"""
import math

from tisph.model.params import InputError, Param
from tisph.model.soluble import CARRIER_PHASES, CARRIERS, SolubleModel
from tisph.model.surfactant import ISOTHERMS, SurfactantModel

SURFACTANT_PARAMS = (
    Param("gamma0", 0.0, "-", "initial uniform surfactant concentration (0: clean interface)", 0.0, 10.0),
    Param("Pe_s", 10.0, "-", "surface Peclet number G R^2 / D_s (P15)", 0.01, 1e4, live=True),
    Param("beta", 1.0 / 3.0, "-", "slope of the linear isotherm alpha_hat (1 - beta Gamma) (P14)", 0.0, 10.0,
          live=True),
    Param("alpha_hat_ratio", 1.5, "-", "clean surface tension alpha_hat / alpha(Gamma0)", 1.0, 100.0, live=True),
    Param("isotherm", "linear", "-", "equation of state alpha(Gamma)", choices=ISOTHERMS),
    Param("gamma_inf", 3.0, "-", "Langmuir saturation concentration Gamma_inf", 0.01, 100.0),
    Param("D_n_ratio", 1.0, "-", "normal (band-smoothing) diffusivity D_n / D_s", 0.0, 10.0, live=True),
    Param("marangoni", True, "-", "apply the Marangoni stress grad_s alpha (P10)"),
)
SOLUBLE_PARAMS = (  # a soluble surfactant (module docstring)
    Param("soluble_in", "none", "-", "phase(s) whose bulk carries the surfactant (none: insoluble, the paper's)",
          choices=CARRIERS),
    Param("Pe_b", 10.0, "-", "bulk Peclet number G R^2 / D_b (soluble)", 0.01, 1e4, live=True),
    Param("Bi", 1.0, "-", "Biot number k_d / G: desorption rate against the shear rate (soluble; 0: no exchange)",
          0.0, 1000.0, live=True),
    Param("adsorption_depth", 1.0, "R", "h_a = Gamma0 / C_eq: bulk depth holding the interface's surfactant "
          "(soluble)", 1e-3, 100.0),
)


def soluble_model(values: dict) -> SolubleModel | None:
    """The bulk side of a soluble surfactant in Langmuir equilibrium with Gamma0, or None (insoluble)."""
    if values["soluble_in"] == "none":
        return None
    g0, g_inf, depth = values["gamma0"], values["gamma_inf"], values["adsorption_depth"]
    if g0 >= g_inf:
        raise InputError(f"parameter 'gamma0' = {g0:g} must be below 'gamma_inf' = {g_inf:g} for a soluble "
                         "surfactant (the equilibrium coverage gamma0 / gamma_inf must be below 1)")
    k_d = values["Bi"]
    return SolubleModel(carriers=CARRIER_PHASES[values["soluble_in"]], bulk_diffusivity=1.0 / values["Pe_b"],
                        k_a=k_d * depth / (g_inf - g0), k_d=k_d, gamma_inf=g_inf, c_eq=g0 / depth)


def linear_alpha_hat_ratio(beta: float, gamma0: float) -> float:
    """alpha_hat / alpha(Gamma0) of the linear isotherm (P14) that keeps alpha(Gamma0) = alpha0: 1/(1 - beta
    Gamma0); infinite for beta Gamma0 >= 1 (no positive alpha_hat does)."""
    return 1.0 / (1.0 - beta * gamma0) if beta * gamma0 < 1 else math.inf


def surfactant_model(values: dict, alpha0: float, diffusivity: float) -> SurfactantModel | None:
    """The model for these parameters, or None for a clean interface (gamma0 = 0)."""
    g0, ratio = values["gamma0"], values["alpha_hat_ratio"]
    if g0 == 0.0:
        return None
    elasticity = 0.0
    if values["isotherm"] == "linear":
        consistent = linear_alpha_hat_ratio(values["beta"], g0)
        if not math.isclose(ratio, consistent, rel_tol=1e-6):
            raise InputError(f"parameters 'alpha_hat_ratio' = {ratio:g} and 'beta' = {values['beta']:g} are "
                             f"inconsistent: alpha(gamma0) = alpha0 needs alpha_hat_ratio = 1/(1 - beta gamma0) = "
                             f"{consistent:.6g}")
    else:
        if g0 >= values["gamma_inf"]:
            raise InputError(f"parameter 'gamma0' = {g0:g} must be below 'gamma_inf' = {values['gamma_inf']:g}")
        elasticity = (1.0 / ratio - 1.0) / math.log(1.0 - g0 / values["gamma_inf"])
    return SurfactantModel(gamma0=g0, diffusivity=diffusivity, normal_diffusivity=values["D_n_ratio"] * diffusivity,
                           isotherm=values["isotherm"], alpha_hat=ratio * alpha0, beta=values["beta"],
                           elasticity=elasticity, gamma_inf=values["gamma_inf"], marangoni=values["marangoni"],
                           soluble=soluble_model(values))
