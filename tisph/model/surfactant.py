"""The insoluble surfactant's physical model (paper P14): the isotherms and their constants, in numpy. The
transport and the Marangoni force are the Taichi terms of tisph/sph/surfactant.py."""
from dataclasses import dataclass

import numpy as np

ISOTHERMS = ("linear", "langmuir")
LANGMUIR_GUARD = 1e-6  # Gamma / Gamma_inf is capped at 1 - LANGMUIR_GUARD


@dataclass(frozen=True)
class SurfactantModel:
    gamma0: float  # initial uniform concentration
    diffusivity: float  # D_s = G R^2 / Pe_s
    normal_diffusivity: float  # D_n
    isotherm: str = "linear"
    alpha_hat: float = 1.0  # surface tension of the clean interface
    beta: float = 0.0  # linear isotherm slope
    elasticity: float = 0.0  # Langmuir E
    gamma_inf: float = 1.0  # Langmuir saturation concentration
    marangoni: bool = True
    soluble: object = None  # soluble.SolubleModel, or None for an insoluble surfactant

    def alpha(self, gamma):
        """The isotherm in numpy (for set-up, tests and post-processing)."""
        g = np.asarray(gamma, dtype=float)
        if self.isotherm == "linear":
            a = self.alpha_hat * (1.0 - self.beta * g)
        else:
            a = self.alpha_hat * (1.0 + self.elasticity * np.log(1.0 - np.minimum(g / self.gamma_inf,
                                                                                 1.0 - LANGMUIR_GUARD)))
        return np.maximum(a, 0.0)
