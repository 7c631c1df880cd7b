"""Numerical parameters derived from a scene's physics, never guessed.

- Sound speed from the Morris, Fox & Zhu (1997) scale analysis: the density may vary by delta (1 %), so
  c^2 >= max(U^2/delta, nu U/(L delta), dp_cap/(rho delta)) (docs/equations.md, C).
- One reference pressure p0 = rho0_k c_k^2 / gamma for all phases, so the phases are in equilibrium at rest;
  each phase's sound speed is c_k = sqrt(gamma p0 / rho0_k).
- Background pressure: EOS (P3) p = p0 (rho/rho0)^gamma + b gives the rest pressure p0 + b. It must keep the
  pressure positive everywhere (tensile instability otherwise), i.e. exceed the largest expected negative
  excursion, taken as rho U^2 + dp_cap. Rest pressure = max(p0, 2 (rho U^2 + dp_cap)), so b = that - p0.
- Time step (Monaghan 2005; Hu & Adams 2006): dt = dt_factor * min(f_cfl 0.25 h/(c + |v|max),
  f_visc 0.125 h^2/nu, f_cap 0.25 sqrt(rho h^3 / (2 pi alpha_max))): each limit has its own safety factor
  (`cfl_factor`, `viscous_factor`, `capillary_factor`; 1 = the quoted coefficients) under the common one.
- Surfactant sub-steps: the explicit surface-diffusion limit 0.125 h^2 / max(D_s, D_n) (the analogue of the
  viscous one) bounds only the surfactant update, which runs ceil(dt / (dt_factor f_surf dt_s)) sub-steps per
  fluid step on that step's geometry (f_surf = `surfactant_factor`). At very low Pe_s it is far below the
  fluid step (Pe_s = 0.2, Re = 1: 5x below the viscous limit), and a sub-step costs a fraction of a fluid step.
- Soluble surfactant (tisph/sph/soluble.py) adds two limits to the sub-steps: bulk diffusion, half the positivity limit
  of its pair form, dt 2 D_b sum_j V_j |F_ij| <= 1, on the lattice (Kernel.lattice_pair_sum), so C stays >= 0
  for local volume sums up to twice the lattice's; and the exchange (SXT), 1 / (k_a C_eq + k_d + k_a (Gamma_inf
  - Gamma0) L), beyond which an explicit step overshoots the Langmuir equilibrium it relaxes to. The first two
  terms are the interface's rate with the bulk held fixed; the last is the rate of a carrier next to the
  interface, which holds about dx C per unit area, not h_a C: L = max_j sum_i A_i W_ij / S_i on the lattice
  (soluble.lattice_carrier_sum, 1.10/dx in 2D and 1.24/dx in 3D for the quintic at h = dx): the limit is 8x
  (R/dx = 10) to 16x (R/dx = 20) below the interface's alone at the defaults and h_a = R. These two are
  derived bounds, so no safety factor above 1 lengthens them (Numerics.surfactant_substep).
  `surfactant_substeps_max` (saved with the derived numerics) is the sub-step count of the largest fluid step.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, replace

from tisph.model.kernels import SUPPORT_FACTOR, SmoothingKernel
from tisph.model.setup import Setup
from tisph.model.soluble import lattice_carrier_sum

EOS_EXPONENT = 7.0  # EOS exponent (P3)


@dataclass(frozen=True)
class Numerics:
    h: float
    dx: float
    support: float  # kernel radius (3h quintic, 2h Wendland)
    sound_speed: tuple  # per phase
    p0: float
    b: float
    rest_pressure: float
    dt_cfl0: float  # CFL limit at rest (|v| = 0)
    dt_viscous: float
    dt_surface_tension: float
    dt_surface_diffusion: float
    dt_bulk_diffusion: float
    dt_exchange: float
    dt_factor: float
    density_variation: float
    rho_min: float  # lightest phase, for the surface-tension limit
    cfl_factor: float  # each limit's own safety factor (DT), under the common dt_factor
    viscous_factor: float
    capillary_factor: float
    surfactant_factor: float

    @property
    def c_max(self) -> float:
        return max(self.sound_speed)

    def limits(self, v_max: float, alpha_max: float | None = None) -> dict:
        """The fluid step's limits (DT) for the current maximum speed (and largest surface tension), each times
        its own safety factor."""
        dt_st = self.dt_surface_tension if alpha_max is None else surface_tension_dt(self, alpha_max)
        return {"cfl": self.cfl_factor * 0.25 * self.h / (self.c_max + v_max),
                "viscous": self.viscous_factor * self.dt_viscous, "capillary": self.capillary_factor * dt_st}

    def dt(self, v_max: float, alpha_max: float | None = None) -> float:
        """The adaptive time step: dt_factor times the smallest limit."""
        return self.dt_factor * min(self.limits(v_max, alpha_max).values())

    @property
    def dt_surfactant(self) -> float:
        """The smallest of the surfactant limits (surface diffusion, bulk diffusion, exchange), no factor."""
        return min(self.dt_surface_diffusion, self.dt_bulk_diffusion, self.dt_exchange)

    def surfactant_substep(self) -> float:
        """The longest surfactant sub-step (DT): the surface-diffusion limit times dt_factor and its own factor;
        the bulk-diffusion and exchange limits are derived bounds (positivity of C, no overshoot of the Langmuir
        equilibrium: SB, SXT), not rules of thumb, so no factor lengthens them: dt_factor only where it is
        below 1."""
        bound = min(self.dt_factor, 1.0)
        return min(self.dt_factor * self.surfactant_factor * self.dt_surface_diffusion,
                   bound * self.dt_bulk_diffusion, bound * self.dt_exchange)

    def surfactant_substeps(self, dt: float) -> int:
        """Surfactant sub-steps for a fluid step dt: each within surfactant_substep()."""
        limit = self.surfactant_substep()
        return 1 if limit == math.inf else max(1, math.ceil(dt / limit * (1.0 - 1e-12)))

    @property
    def surfactant_substeps_max(self) -> int:
        """The sub-steps of a fluid step at the largest dt it can take (at rest: CFL, viscous and capillary limit
        at alpha; a larger alpha_max or any speed only shortens the step): the most a step runs."""
        return self.surfactant_substeps(self.dt(0.0))

    def as_dict(self) -> dict:
        return asdict(self) | {"dt_surfactant": self.dt_surfactant, "surfactant_substep": self.surfactant_substep(),
                           "surfactant_substeps_max": self.surfactant_substeps_max}


def surface_tension_dt(num: Numerics, alpha_max: float) -> float:
    return math.inf if alpha_max <= 0 else 0.25 * math.sqrt(num.rho_min * num.h**3 / (2 * math.pi * alpha_max))


def surfactant_dt(setup: Setup, h: float) -> float:
    model = setup.surfactant
    if model is None:
        return math.inf
    d_max = max(model.diffusivity, model.normal_diffusivity)
    return 0.125 * h**2 / d_max if d_max > 0 else math.inf


def exchange_carrier_sum(setup: Setup, h: float) -> float:
    """L of the exchange limit (SXT): soluble.lattice_carrier_sum for this set-up's kernel, densities (the
    colour gradient weights them) and carrier phases."""
    densities = tuple(float(p.rho0) for p in setup.phases)
    return lattice_carrier_sum(setup.dim, h, setup.dx, setup.kernel, densities, setup.surfactant.soluble.carriers)


def soluble_dts(setup: Setup, h: float) -> tuple[float, float]:
    """(bulk diffusion, exchange) limits of a soluble surfactant (DT, SXT); (inf, inf) without one."""
    soluble = setup.surfactant.soluble if setup.surfactant is not None else None
    if soluble is None:
        return math.inf, math.inf
    pair_sum = SmoothingKernel(setup.dim, h, setup.kernel).lattice_pair_sum(setup.dx)
    d_b, rate = soluble.bulk_diffusivity, soluble.exchange_rate(exchange_carrier_sum(setup, h))
    return (0.5 / (2.0 * d_b * pair_sum) if d_b > 0 else math.inf), (1.0 / rate if rate > 0 else math.inf)


# Each time-step limit's own safety factor (DT, the scene parameter `<limit>_factor`): its default, and the
# largest factor benchmarks/dt_limits.py finds stable and accurate (benchmarks/results/dt_limits.json), which
# the factor times dt_factor may not exceed (tisph/scenes/base.py check_step_factors).
STEP_FACTOR_DEFAULT = {"cfl": 3.0, "viscous": 2.0, "capillary": 1.5, "surfactant": 3.0}  # benchmarks/step_front.py
STEP_FACTOR_MAX = {"cfl": 8.0, "viscous": 3.0, "capillary": 2.0, "surfactant": 4.0}
LIMITS = tuple(STEP_FACTOR_MAX)
DENSITY_VARIATION = 0.01  # the default admissible density variation delta of the sound speed (C)


def derive_from(setup: Setup, values: dict) -> Numerics:
    """derive() with a scene's resolved numerical parameters (dt_factor, density_variation, the limit factors)."""
    return derive(setup, values["dt_factor"], values["density_variation"],
                  **{name: values[f"{name}_factor"] for name in LIMITS})


def derive(setup: Setup, dt_factor: float = 1.0, density_variation: float = DENSITY_VARIATION,
           **limit_factors) -> Numerics:
    """The numerics of a set-up; limit_factors: cfl, viscous, capillary, surfactant (STEP_FACTOR_DEFAULT where
    not given)."""
    unknown = set(limit_factors) - set(LIMITS)
    if unknown:
        raise TypeError(f"unknown limit factors {sorted(unknown)}: allowed {', '.join(LIMITS)}")
    limit_factors = {**STEP_FACTOR_DEFAULT, **limit_factors}
    h = setup.h
    U, L, delta = setup.velocity_scale, setup.length_scale, density_variation
    rho_min = min(p.rho0 for p in setup.phases)
    rho_max = max(p.rho0 for p in setup.phases)
    nu_max = max(p.eta / p.rho0 for p in setup.phases)
    c2 = max(U**2 / delta, nu_max * U / (L * delta), setup.capillary_pressure / (rho_min * delta), 1e-12)
    p0 = rho_max * c2 / EOS_EXPONENT  # the densest phase then has sound speed sqrt(c2); lighter ones are faster
    sound = tuple(math.sqrt(EOS_EXPONENT * p0 / p.rho0) for p in setup.phases)
    rest = max(p0, 2.0 * (rho_max * U**2 + setup.capillary_pressure))
    dt_bulk, dt_exchange = soluble_dts(setup, h)
    num = Numerics(
        h=h, dx=setup.dx, support=SUPPORT_FACTOR[setup.kernel] * h, sound_speed=sound, p0=p0, b=rest - p0,
        rest_pressure=rest,
        dt_cfl0=0.25 * h / max(sound), dt_viscous=0.125 * h**2 / nu_max if nu_max > 0 else math.inf,
        dt_surface_tension=math.inf, dt_surface_diffusion=surfactant_dt(setup, h),
        dt_bulk_diffusion=dt_bulk, dt_exchange=dt_exchange, dt_factor=dt_factor,
        density_variation=delta, rho_min=rho_min, **{f"{k}_factor": float(v) for k, v in limit_factors.items()},
    )
    return replace(num, dt_surface_tension=surface_tension_dt(num, setup.alpha))
