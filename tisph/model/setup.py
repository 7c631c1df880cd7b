"""The physical model a scene hands to the solver: particles, phases, boundaries and flow scales.

Axis convention: index 0 is x (flow direction, periodic); the last index is z (shear gradient direction,
moving walls at z = +-Lz/2). In 3D index 1 is y (vorticity direction). 2D simulates the paper's x-z plane.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

FLUID, WALL = 0, 1  # particle kinds
BULK, DROP = 0, 1  # the phases of the drop scenes (the suspending liquid, the drop)
AXIS_MODES = ("periodic", "mirror", "wall")


@dataclass(frozen=True)
class Phase:
    rho0: float  # reference density
    eta: float  # dynamic viscosity
    pressure: float = 0.0  # initial pressure above the rest pressure (a drop's Laplace jump)


@dataclass
class Setup:
    dim: int
    dx: float
    h_factor: float  # h / dx
    box_lo: np.ndarray  # fluid domain, shape (dim,)
    box_hi: np.ndarray
    axes: tuple  # one of AXIS_MODES per axis
    x: np.ndarray  # (N, dim) positions, fluid and wall particles
    phase: np.ndarray  # (N,) phase index
    kind: np.ndarray  # (N,) FLUID or WALL
    phases: tuple  # Phase per phase index
    v: np.ndarray | None = None  # initial velocity, zero if None
    u_wall: float = 0.0  # walls at z = +-Lz/2 move at +-u_wall along x
    alpha: float = 0.0  # surface-tension coefficient (0: no surface tension compiled)
    velocity_scale: float = 1.0  # U of the Morris scale analysis
    length_scale: float = 1.0  # L of the Morris scale analysis
    capillary_pressure: float = 0.0  # largest expected capillary pressure jump
    surfactant: object = None  # SurfactantModel, or None for a clean interface
    gamma_init: np.ndarray | None = None  # (N,) initial Gamma per particle; uniform gamma0 if None
    bulk_init: np.ndarray | None = None  # (N,) initial bulk C per particle (soluble surfactant); C_eq if None
    kernel: str = "quintic"  # smoothing kernel (kernel.KERNELS), a compile-time choice

    def __post_init__(self):
        n = len(self.x)
        if self.v is None:
            self.v = np.zeros((n, self.dim))
        assert self.x.shape == (n, self.dim) and self.phase.shape == (n,) and self.kind.shape == (n,)
        assert len(self.axes) == self.dim and all(a in AXIS_MODES for a in self.axes)

    def initial_gamma(self) -> np.ndarray:
        if self.gamma_init is not None:
            return self.gamma_init
        return np.full(len(self.x), self.surfactant.gamma0)

    def initial_concentration(self) -> np.ndarray:
        """The initial bulk concentration per particle (used on the carrier phases only)."""
        if self.bulk_init is not None:
            return self.bulk_init
        return np.full(len(self.x), self.surfactant.soluble.c_eq)

    @property
    def n_fluid(self) -> int:
        return int(np.sum(self.kind == FLUID))

    @property
    def n_wall(self) -> int:
        return int(np.sum(self.kind == WALL))

    @property
    def h(self) -> float:
        return self.h_factor * self.dx


def lattice(lo, hi, dx) -> np.ndarray:
    """Cell-centred square/cubic lattice filling the box [lo, hi] with spacing dx."""
    axes = [lo[a] + dx * (np.arange(int(round((hi[a] - lo[a]) / dx))) + 0.5) for a in range(len(lo))]
    grids = np.meshgrid(*axes, indexing="ij")
    return np.stack([g.ravel() for g in grids], axis=1)


def wall_layers(lo, hi, dx, layers: int) -> np.ndarray:
    """Dummy-particle layers below z = lo[-1] and above z = hi[-1], spanning the other axes."""
    below_lo, below_hi = np.array(lo, float), np.array(hi, float)
    below_lo[-1], below_hi[-1] = lo[-1] - layers * dx, lo[-1]
    above_lo, above_hi = np.array(lo, float), np.array(hi, float)
    above_lo[-1], above_hi[-1] = hi[-1], hi[-1] + layers * dx
    return np.concatenate([lattice(below_lo, below_hi, dx), lattice(above_lo, above_hi, dx)])
