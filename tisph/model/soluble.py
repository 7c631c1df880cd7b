"""The soluble surfactant's physical model (docs/equations.md, SB, SX, SXT): the carrier phases, the Langmuir
exchange constants, and the lattice sum its exchange time step is derived from, in numpy. The Taichi terms are
tisph/sph/soluble.py."""
import functools
import math
from dataclasses import dataclass

import numpy as np

from tisph.model.interface import NORMAL_THRESHOLD
from tisph.model.kernels import SUPPORT_FACTOR, SmoothingKernel

CARRIERS = ("none", "bulk", "drop", "both")  # the phase(s) with bulk surfactant; none: insoluble
CARRIER_PHASES = {"none": (), "bulk": (0,), "drop": (1,), "both": (0, 1)}


@dataclass(frozen=True)
class SolubleModel:
    carriers: tuple  # phase indices carrying bulk surfactant
    bulk_diffusivity: float  # D_b = G R^2 / Pe_b
    k_a: float  # adsorption rate constant
    k_d: float  # desorption rate constant = Bi G
    gamma_inf: float  # Langmuir saturation concentration
    c_eq: float  # the bulk concentration in equilibrium with Gamma0

    def equilibrium_gamma(self, c):
        """Gamma of Langmuir equilibrium with bulk concentration c: Gamma_inf k_a c / (k_a c + k_d)."""
        c = np.asarray(c, dtype=float)
        return self.gamma_inf * self.k_a * c / (self.k_a * c + self.k_d)

    def constants(self, gamma0: float) -> dict:
        """The derived constants a run prints and saves: rates, C_eq, D_b, the equilibrium coverage
        Gamma0 / Gamma_inf and the adsorption number k_a C_eq / k_d."""
        return {"k_a": self.k_a, "k_d": self.k_d, "C_eq": self.c_eq, "D_b": self.bulk_diffusivity,
                "coverage": gamma0 / self.gamma_inf,
                "adsorption_number": self.k_a * self.c_eq / self.k_d if self.k_d > 0 else 0.0}

    @property
    def relaxation_rate(self) -> float:
        """k_a C_eq + k_d: the rate at which Gamma relaxes to equilibrium at C_eq with the bulk held fixed (the
        interface's side of the exchange's dt limit, SXT)."""
        return self.k_a * self.c_eq + self.k_d

    def carrier_rate(self, carrier_sum: float) -> float:
        """k_a (Gamma_inf - Gamma_eq) L: the rate at which a carrier next to the interface is emptied or filled
        by the exchange at equilibrium, L = max_j sum_i A_i W_ij / S_i (lattice_carrier_sum; SXT). 0 without
        adsorption (Bi = 0: k_a = k_d = 0, where the equilibrium Gamma would be 0/0)."""
        if self.k_a == 0.0:
            return 0.0
        return self.k_a * (self.gamma_inf - float(self.equilibrium_gamma(self.c_eq))) * carrier_sum

    def exchange_rate(self, carrier_sum: float) -> float:
        """relaxation_rate + carrier_rate: a bound on the fastest rate of the exchange linearised about the
        equilibrium (SXT); 1 / exchange_rate is the exchange's dt limit."""
        return self.relaxation_rate + self.carrier_rate(carrier_sum)


def lattice_orientations(dim: int) -> list:
    """The flat interfaces lattice_carrier_sum tries: unit normals over the lattice's fundamental domain
    (0 <= n_1 <= n_2 in 2D, 0 <= n_1 <= n_2 <= n_3 in 3D; the cubic symmetries give the rest), the axis
    included. (The plane's offset from the lattice points does not matter: a tilted plane meets every offset
    somewhere, and one along an axis cuts the lattice between the same two layers at every offset.)"""
    if dim == 2:
        angles = [0.0] + [math.radians(45.0 * (k + 0.5) / 12) for k in range(12)]
        normals = [np.array([math.sin(a), math.cos(a)]) for a in angles]
    else:
        tilts = (0.0, 0.1, 0.3, 0.5, 0.7, 0.9)
        normals = [np.array([a, b, 1.0]) / math.sqrt(a * a + b * b + 1.0) for b in tilts for a in tilts if a <= b]
    return normals


@functools.lru_cache(maxsize=32)
def lattice_carrier_sum(dim: int, h: float, dx: float, kernel: str = "quintic", densities: tuple = (1.0, 1.0),
                        carriers: tuple = (0,)) -> float:
    """L = max over carriers j of sum_i A_i W_ij / S_i (i over the interface particles in reach, j itself
    included if it has a normal; SXT), on the full lattice of spacing dx cut by a flat interface between phase
    0 and phase 1, the largest over lattice_orientations. Everything as the code computes it: V = 1/sum W (P7),
    grad c with the density-weighted c~_ij and the normal threshold (CG, tisph/sph/interface.py), S_i = sum_j W_ij V_j
    over the carriers (SX). A tilted plane cuts the lattice in steps, and a carrier at a step's corner sees
    more interface than one on a plane along an axis (2D quintic, h = dx: L dx = 0.826 along an axis, 1.10
    at the steps). 1/length: the carrier's exchange rate is k_a (Gamma_inf - Gamma) L."""
    k = SmoothingKernel(dim, h, kernel)
    reach = int(math.ceil(SUPPORT_FACTOR[kernel] * h / dx))
    side = np.arange(-reach, reach + 1)
    offsets = np.stack(np.meshgrid(*([side] * dim), indexing="ij"), -1).reshape(-1, dim)
    dist = np.linalg.norm(offsets, axis=1) * dx
    near = (dist > 0.0) & (dist < SUPPORT_FACTOR[kernel] * h)
    offsets, dist = offsets[near], dist[near]
    w, f, w0 = k.w_numpy(dist), k.dw_dr_numpy(dist) / dist, float(k.w_numpy(0.0))
    vol = 1.0 / (w0 + float(np.sum(w)))  # V_i = 1 / sum_j W_ij (P7), the same at every lattice point
    inner = reach  # carriers j with |p|_inf <= inner; their partners i within inner + reach; phases beyond
    outer = inner + 2 * reach
    axis = np.arange(-outer, outer + 1)
    points = np.stack(np.meshgrid(*([axis] * dim), indexing="ij"), -1).reshape(-1, dim)
    strides = (2 * outer + 1) ** np.arange(dim - 1, -1, -1)  # flat index of p: (p + outer) . strides
    shift = offsets @ strides
    box = np.max(np.abs(points), axis=1)
    mid, carried = np.flatnonzero(box <= inner + reach), np.flatnonzero(box <= inner)
    slot = np.full(len(points), -1)
    slot[mid] = np.arange(len(mid))
    rho, carries = np.asarray(densities, dtype=float), np.isin(np.arange(2), carriers)
    best = 0.0
    for normal in lattice_orientations(dim):
        phase = (points @ normal + 0.5 < 0.0).astype(int)  # the plane 0.5 dx off the lattice point at 0
        ph_i, ph_j = phase[mid], phase[mid[:, None] + shift]
        c_ij = np.where(ph_j != ph_i[:, None], rho[ph_i][:, None] / (rho[ph_i][:, None] + rho[ph_j]), 0.0)
        grad = (2.0 * vol * vol * c_ij * f) @ (-dx * offsets)  # sum_j (V_i^2 + V_j^2) c~_ij F_ij r_ij
        mag = np.linalg.norm(grad, axis=1) / vol  # |grad c_i| (CG)
        weight = vol * (w0 * carries[ph_i] + carries[ph_j] @ w)  # S_i, i itself included if it carries
        exchanging = (mag > NORMAL_THRESHOLD / h) & (weight > 0.0)
        ratio = np.where(exchanging, mag * vol / np.where(exchanging, weight, 1.0), 0.0)  # A_i / S_i
        total = w0 * ratio[slot[carried]] + ratio[slot[carried[:, None] + shift]] @ w
        best = max(best, float(np.max(np.where(carries[phase[carried]], total, 0.0))))
    return best
