"""Interface terms: colour gradient, normals, curvature and the surface force (paper P5, P10).

Adami, Hu & Adams 2010 (JCP, "A new surface tension formulation for multi-phase SPH using a reproducing
divergence approximation"):
- colour gradient (their eqs. 14-15): grad c_i = 1/V_i sum_j (V_i^2 + V_j^2) c~_ij grad W_ij with the
  density-weighted interface value c~_ij = rho_i/(rho_i + rho_j) [c_j != c_i]. It points from i's phase into
  the other one on both sides, and splits the surface delta between the phases in proportion to density,
  so both sides get the same acceleration.
- normal n_i = grad c_i / |grad c_i| where |grad c_i| > NORMAL_THRESHOLD / h; interface area A_i = |grad c_i| V_i.
- curvature by the reproducing divergence approximation ("reproducing", the paper's operator):
  kappa_i = d sum_j phi_j (n_i - s_ij n_j) . grad W_ij V_j / sum_j phi_j r_ij . grad W_ij V_j,
  phi_j = 1 if j has a normal, s_ij = -1 across phases (the other side's normal points the other way).
  It is exact for any field n = c r, for any neighbour set. But normals exist only in a band about +-2h wide,
  narrower than the support 3h, so the masked sums are anisotropic and kappa comes out biased (Laplace jump
  +6 % in 2D at R/dx = 20, 30 and at h = 1.5 dx alike: measured, see docs/validation.md).
- default "tangential": the same numerator over the tangential second moment,
  kappa_i = (d - 1) sum_j phi_j (n_i - s_ij n_j) . r_ij w_ij V_j / sum_j phi_j |(I - n_i n_i) r_ij|^2 w_ij V_j,
  w_ij = (dW/dr)/r. For the unit normal field of a sphere, n_i - n_j = (I - n n) r_ij / R to first order,
  so this returns (d - 1)/R for any truncation of the neighbour set along n (2D Laplace jump -1.9 %).
- surface force (P10): dv_i/dt = -(alpha_i kappa_i n_i - grad_s alpha_i) A_i / m_i; the Marangoni part
  grad_s alpha is compiled only with surfactant.
Interface kernels after the colour gradient run on a compacted list of particles with a normal only.
"""
import taichi as ti

from tisph.model.interface import NORMAL_THRESHOLD
from tisph.model.setup import FLUID

CURVATURE_SCHEMES = ("tangential", "reproducing")


@ti.data_oriented
class InterfaceTerms:
    def __init__(self, sim, curvature: str = "tangential"):
        assert curvature in CURVATURE_SCHEMES
        self.tangential = curvature == "tangential"
        self.s = s = sim
        n, d, real = s.n, s.dim, s.real
        self.grad_c = ti.Vector.field(d, real, n)
        self.normal = ti.Vector.field(d, real, n)
        self.area = ti.field(real, n)
        self.curvature = ti.field(real, n)
        self.has_normal = ti.field(ti.i32, n)
        self.members = ti.field(ti.i32, n)  # compacted indices of particles with a normal
        self.n_members = ti.field(ti.i32, ())

    @ti.kernel
    def colour_gradient(self):
        """grad c, normal and area of the fluid particles with another phase in reach (the grid's `near`
        list; every other particle has grad c = 0); compacts those with a normal."""
        self.colour_gradient_pass()

    @ti.func
    def colour_gradient_pass(self):
        s, nb = self.s, self.s.grid
        self.n_members[None] = 0
        threshold = NORMAL_THRESHOLD / s.numerics.h
        for i in range(s.n):
            self.grad_c[i] = ti.Vector.zero(s.real, s.dim)
            self.has_normal[i] = 0
            self.area[i] = 0.0
            self.curvature[i] = 0.0
            self.normal[i] = ti.Vector.zero(s.real, s.dim)
        for m in range(nb.n_near[None]):
            i = nb.near[m]
            g = ti.Vector.zero(s.real, s.dim)
            vi2, rho_i, ph = s.vol[i] ** 2, s.rho[i], s.phase[i]
            for k in range(nb.count[i]):
                j, img, r = nb.pair(i, k)
                if s.kind[j] == FLUID and s.phase[j] != ph:
                    c_ij = rho_i / (rho_i + s.rho[j])
                    g += (vi2 + s.vol[j] ** 2) * c_ij * s.kernel.f(r.norm()) * r
            g /= s.vol[i]
            mag = g.norm()
            self.grad_c[i] = g
            if mag > threshold:
                self.has_normal[i] = 1
                self.normal[i] = g / mag
                self.area[i] = mag * s.vol[i]
                self.members[ti.atomic_add(self.n_members[None], 1)] = i

    @ti.kernel
    def curvature_and_force(self):
        """Reproducing-divergence curvature and the capillary force (P10) on interface particles."""
        self.curvature_and_force_pass()

    @ti.func
    def curvature_and_force_pass(self):
        s, nb = self.s, self.s.grid
        for m in range(self.n_members[None]):
            i = self.members[m]
            n_i, ph = self.normal[i], s.phase[i]
            num, den = 0.0, 0.0
            for k in range(nb.count[i]):
                j, img, r = nb.pair(i, k)
                if self.has_normal[j]:
                    dw = s.kernel.f(r.norm())
                    sign = 1.0 if s.phase[j] == ph else -1.0
                    n_j = nb.reflect(self.normal[j], img)
                    num += (n_i - sign * n_j).dot(r) * dw * s.vol[j]
                    if ti.static(self.tangential):
                        r_t = r - r.dot(n_i) * n_i
                        den += r_t.dot(r_t) * dw * s.vol[j]
                    else:
                        den += r.dot(r) * dw * s.vol[j]
            scale = (s.dim - 1) if ti.static(self.tangential) else s.dim
            kappa = scale * num / den if den != 0.0 else 0.0
            self.curvature[i] = kappa
            force = s.live[None].alpha * kappa * n_i
            if ti.static(s.has_surfactant):
                force = s.surfactant.alpha[i] * kappa * n_i - s.surfactant.grad_s_alpha(i)
            s.acc[i] -= force * self.area[i] / s.mass[ph]  # (P10)
