"""Multiphase fluid terms of Hu & Adams: summation density, EOS, pressure and viscous forces.

(P7) rho_i = m_i sum_j W_ij, V_i = 1 / sum_j W_ij           (Hu & Adams 2006, number density)
(P3) p_i = p0 (rho_i / rho0_i)^gamma + b
(P8) dv_i/dt = -1/m_i sum_j (V_i^2 + V_j^2) (rho_j p_i + rho_i p_j)/(rho_i + rho_j) grad W_ij
(P9) dv_i/dt = +1/m_i sum_j (V_i^2 + V_j^2) 2 eta_i eta_j/(eta_i + eta_j) (v_i - v_j)/r_ij dW/dr
Wall (dummy) particles enter with the pressure, density and velocity of tisph/sph/boundary.py. With a soluble
surfactant the force pass also sums the bulk diffusion terms (tisph/sph/soluble.py, SB), which need the same F_ij.
"""
import taichi as ti

from tisph.model.numerics import EOS_EXPONENT
from tisph.model.setup import FLUID


@ti.data_oriented
class FluidTerms:
    def __init__(self, sim):
        self.s = sim

    @ti.func
    def eos(self, rho, phase):  # (P3)
        s = self.s
        return s.live[None].p0 * (rho / s.rho0[phase]) ** EOS_EXPONENT + s.live[None].b

    @ti.func
    def pair_viscosity(self, i, j):
        """Harmonic mean of (P9); a wall takes the viscosity of the fluid particle it meets."""
        s = self.s
        eta_i = s.eta[s.phase[i]]
        eta_ij = eta_i
        if ti.static(s.viscosity_contrast):
            if s.kind[j] == FLUID:
                eta_j = s.eta[s.phase[j]]
                eta_ij = 2.0 * eta_i * eta_j / (eta_i + eta_j)
        return eta_ij

    @ti.func
    def viscous_velocity(self, j):
        """The velocity (P9) sees of j: v, or for a wall particle its no-slip extrapolation, which
        boundary.walls() writes into v_visc together with v for the fluid (no kind test per pair)."""
        s = self.s
        v = s.v[j]
        if ti.static(s.has_walls):
            v = s.v_visc[j]
        return v

    @ti.kernel
    def density(self):
        """(P7) and (P3) for fluid particles from the kernel sum the neighbour-list build computed; records
        the largest relative density error."""
        self.density_pass()

    @ti.func
    def density_pass(self):
        s = self.s
        s.stats[None].density_error = 0.0
        for i in range(s.n):
            if s.kind[i] == FLUID:
                sigma = s.grid.kernel_sum[i]
                ph = s.phase[i]
                s.vol[i] = 1.0 / sigma
                s.rho[i] = s.mass[ph] * sigma
                s.p[i] = self.eos(s.rho[i], ph)
                err = abs(s.rho[i] / s.rho0[ph] - 1.0)
                if err > s.stats[None].density_error:  # read first: the atomic (a shared line) stays rare
                    ti.atomic_max(s.stats[None].density_error, err)

    @ti.kernel
    def forces(self):
        """Pressure (P8) and viscous (P9) accelerations of fluid particles, written to acc."""
        self.forces_pass()

    @ti.func
    def forces_pass(self):
        s, nb = self.s, self.s.grid
        for i in range(s.n):
            if s.kind[i] == FLUID:
                acc = ti.Vector.zero(s.real, s.dim)
                bulk_terms = 0.0  # soluble surfactant: the bulk diffusion terms share this pair loop
                vi2, rho_i, p_i, v_i = s.vol[i] ** 2, s.rho[i], s.p[i], s.v[i]
                for k in range(nb.count[i]):
                    j, img, r = nb.pair(i, k)
                    f = s.kernel.f(r.norm())  # (dW/dr)/r: grad_i W_ij = f r_ij
                    vol_sq = vi2 + s.vol[j] ** 2  # V_i^2 + V_j^2 of (P8), (P9)
                    p_ij = (s.rho[j] * p_i + rho_i * s.p[j]) / (rho_i + s.rho[j])
                    acc -= vol_sq * p_ij * f * r  # (P8)
                    v_j = nb.reflect(self.viscous_velocity(j), img)
                    acc += vol_sq * self.pair_viscosity(i, j) * f * (v_i - v_j)  # (P9)
                    if ti.static(s.has_bulk):
                        bulk_terms += s.bulk.diffusion_term(i, j, f)
                s.acc[i] = acc / s.mass[s.phase[i]]
                if ti.static(s.has_bulk):
                    s.bulk.rate[i] = s.bulk.diffusion_rate(i, bulk_terms)
