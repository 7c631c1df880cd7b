"""Insoluble surfactant on the interface (paper P6, P11, P14; Adami, Hu & Adams 2010, JCP 229:1909).

- Each particle with a normal carries surfactant mass m_s; Gamma_i = m_s,i / A_i, A_i = |grad c_i| V_i.
- Transport (P11), conservative pair form over interface-interface pairs only (phi_i phi_j = 1):
    dm_s,i/dt = sum_j (lambda_i V_i^2 + lambda_j V_j^2) . grad W_ij,
    lambda = [D_s (I - n n) grad Gamma + D_n (n n) grad Gamma] |grad c|.
  The pair term is antisymmetric in i <-> j (also through the mirror planes), so sum m_s is conserved to
  round-off. The normal part (coefficient D_n) is the paper's numerical smoothing across the interface band;
  its form is our choice (the paper gives none): the same conservative pair form, projected on n.
- grad Gamma uses the first-order kernel-gradient correction over interface neighbours,
  grad Gamma_i = -B_i^-1 sum_j phi_j V_j (Gamma_j - Gamma_i) grad W_ij, B_i = sum_j phi_j V_j grad W_ij (x) r_ij,
  exact for linear Gamma although the interface band truncates the neighbour set.
- The band truncates the divergence in (P11) too: its tangential kernel moment M_i = -sum_j phi_j V_j
  |(I - n_i n_i) r_ij|^2 (dW/dr)/r falls below the full-support value d - 1, and diffusion runs slow (-6.6 %
  decay rate in 2D at R/dx = 20). Each pair is scaled by the symmetric factor (tau_i + tau_j)/2 with
  tau_i = min((d - 1)/M_i, TAU_MAX), which keeps the pair term antisymmetric (conservation is untouched).
- Positivity: the pair form has no maximum principle, and at the tips (steep Gamma gradients, Pe_s = 100)
  it can drain a particle below zero. Flux limiting (Zalesak 1979, flux-corrected transport): a particle whose
  outflow over dt exceeds its m_s pays only the fraction psi_i = m_s,i / (dt outflow_i) of each outgoing pair
  flux; the receiving side gets the same scaled flux, so the limiter conserves sum m_s exactly.
- Insolubility when particles enter or leave the band: a particle that gains a normal starts with m_s = 0 and
  fills by diffusion; a particle that loses its normal hands all its m_s to its interface neighbours j in
  proportion to W_ij A_j (a gather, so it is deterministic and conserves the total). If it has no interface
  neighbour its mass waits on it (reported as `stranded`) until it rejoins the band.
- Isotherms (P14): linear alpha = alpha_hat (1 - beta Gamma), clipped at 0; Langmuir
  alpha = alpha_hat [1 + E ln(1 - Gamma/Gamma_inf)], clipped at 0, Gamma guarded below Gamma_inf.
- Marangoni (P10): grad_s alpha = alpha'(Gamma) (I - n n) grad Gamma.
- Diagnostics: Gamma_max/min over particles, `interface_area` = sum A_i and `gamma_mean` = sum m_s / sum A
  (the surface-dilution measure), and `gamma_max_smooth`, the maximum of the kernel-averaged
  concentration sum m_s W / sum A W, which band-edge particles with a tiny A_i cannot spike.
"""
import taichi as ti

from tisph.model.setup import FLUID
from tisph.model.surfactant import LANGMUIR_GUARD, SurfactantModel

AREA_FLOOR = 1e-6  # A_i below AREA_FLOOR * dx^(d-1) counts as no area when computing Gamma
TAU_MAX = 2.0  # band correction cap: a particle with few interface neighbours (a tip, a shed droplet) would
# otherwise get a huge factor, diffuse far past the explicit stability limit and undershoot to Gamma < 0


@ti.data_oriented
class SurfactantTerms:
    def __init__(self, sim, model: SurfactantModel):
        self.s, self.model = sim, model
        self.langmuir = model.isotherm == "langmuir"
        self.marangoni = model.marangoni
        n, d, real = sim.n, sim.dim, sim.real
        self.mass = ti.field(real, n)  # m_s, kept in cell order with the particles
        self.rate = ti.field(real, n)
        self.gamma = ti.field(real, n)
        self.alpha = ti.field(real, n)
        self.grad_gamma = ti.Vector.field(d, real, n)
        self.tau = ti.field(real, n)  # band correction of the divergence
        self.outflow = ti.field(real, n)  # sum of a particle's outgoing pair fluxes
        self.limiter = ti.field(real, n)  # share of its outflow a particle can pay in this step
        self.share = ti.field(real, n)  # sum_j W_ij A_j of a particle leaving the band
        self.coef = ti.Struct.field({"D_s": real, "D_n": real, "alpha_hat": real, "beta": real, "E": real,
                                     "gamma_inf": real}, shape=())
        self.totals = ti.Struct.field({"mass": real, "stranded": real, "gamma_max": real, "gamma_min": real,
                                       "alpha_min": real, "area": real}, shape=())
        self.area_floor = AREA_FLOOR * sim.setup.dx ** (d - 1)
        self.set_coefficients(model)

    def set_coefficients(self, model: SurfactantModel):
        c = self.coef[None]
        c.D_s, c.D_n, c.alpha_hat, c.beta = model.diffusivity, model.normal_diffusivity, model.alpha_hat, model.beta
        c.E, c.gamma_inf = model.elasticity, model.gamma_inf

    # ---- isotherm (P14) ------------------------------------------------------------------------
    @ti.func
    def isotherm(self, g):
        """(alpha, d alpha / d Gamma), clipped at alpha = 0."""
        c = self.coef[None]
        a, slope = 0.0, 0.0
        if ti.static(self.langmuir):
            x = ti.min(g / c.gamma_inf, 1.0 - LANGMUIR_GUARD)
            a = c.alpha_hat * (1.0 + c.E * ti.log(1.0 - x))
            slope = -c.alpha_hat * c.E / (c.gamma_inf * (1.0 - x))
        else:
            a = c.alpha_hat * (1.0 - c.beta * g)
            slope = -c.alpha_hat * c.beta
        if a <= 0.0:
            a, slope = 0.0, 0.0
        return a, slope

    # ---- set-up --------------------------------------------------------------------------------
    @ti.kernel
    def seed(self, gamma_init: ti.types.ndarray()):
        """m_s = Gamma_init A on every particle with a normal (particle-id ordered initial Gamma)."""
        it = self.s.interface
        for i in range(self.s.n):
            self.mass[i] = 0.0
            if it.has_normal[i]:
                self.mass[i] = gamma_init[self.s.pid[i]] * it.area[i]

    # ---- per step ------------------------------------------------------------------------------
    @ti.kernel
    def hand_over(self):
        """Particles that lost their normal give their m_s to interface neighbours (in proportion W A)."""
        self.hand_over_pass()

    @ti.func
    def hand_over_pass(self):
        s, nb, it = self.s, self.s.grid, self.s.interface
        for i in range(s.n):
            self.share[i] = 0.0
            if self.mass[i] != 0.0 and not it.has_normal[i]:
                total = 0.0
                for k in range(nb.count[i]):
                    j, img, r = nb.pair(i, k)
                    if it.has_normal[j]:
                        total += s.kernel.w(r.norm()) * it.area[j]
                self.share[i] = total
        for m in range(it.n_members[None]):
            j = it.members[m]
            gain = 0.0
            for k in range(nb.count[j]):
                i, img, r = nb.pair(j, k)
                if self.share[i] > 0.0:
                    gain += self.mass[i] * s.kernel.w(r.norm()) * it.area[j] / self.share[i]
            self.mass[j] += gain
        for i in range(s.n):
            if self.share[i] > 0.0:
                self.mass[i] = 0.0

    @ti.kernel
    def concentration(self):
        """Gamma = m_s / A and alpha(Gamma) on interface particles."""
        self.concentration_pass()

    @ti.func
    def concentration_pass(self):
        it = self.s.interface
        for i in range(self.s.n):
            g = 0.0
            if it.has_normal[i]:
                g = self.mass[i] / ti.max(it.area[i], self.area_floor)
            self.gamma[i] = g
            self.alpha[i] = self.isotherm(g)[0]

    @ti.kernel
    def gradient(self):
        """Corrected grad Gamma over interface neighbours."""
        self.gradient_pass()

    @ti.func
    def gradient_pass(self):
        s, nb, it = self.s, self.s.grid, self.s.interface
        for m in range(it.n_members[None]):
            i = it.members[m]
            b = ti.Matrix.zero(s.real, s.dim, s.dim)
            acc = ti.Vector.zero(s.real, s.dim)
            n_i, moment = it.normal[i], 0.0
            for k in range(nb.count[i]):
                j, img, r = nb.pair(i, k)
                if it.has_normal[j]:
                    f = s.kernel.f(r.norm())  # (dW/dr) / r: grad W = f r
                    b += s.vol[j] * f * r.outer_product(r)
                    acc += s.vol[j] * (self.gamma[j] - self.gamma[i]) * f * r
                    r_t = r - r.dot(n_i) * n_i
                    moment -= s.vol[j] * r_t.dot(r_t) * f
            g = ti.Vector.zero(s.real, s.dim)
            if ti.abs(b.determinant()) > 1e-12 * ti.abs(b.trace()) ** s.dim:
                g = -(b.inverse() @ acc)
            self.grad_gamma[i] = g
            self.tau[i] = ti.min((s.dim - 1) / moment, TAU_MAX) if moment > 0.0 else 1.0

    @ti.func
    def flux(self, i):
        """lambda_i of (P11): tangential (D_s) and normal (D_n) diffusive flux times |grad c|."""
        it = self.s.interface
        n, g = it.normal[i], self.grad_gamma[i]
        g_n = g.dot(n) * n
        return (self.coef[None].D_s * (g - g_n) + self.coef[None].D_n * g_n) * it.grad_c[i].norm()

    @ti.func
    def pair_flux(self, i, k):
        """The contribution of the k-th neighbour pair to dm_s,i/dt (P11); antisymmetric in i <-> j.
        Zero unless both particles are on the interface. Returns (j, flux)."""
        s, nb, it = self.s, self.s.grid, self.s.interface
        j, img, r = nb.pair(i, k)
        f = 0.0
        if it.has_normal[j]:
            lam_i = self.flux(i) * s.vol[i] ** 2
            lam_j = nb.reflect(self.flux(j), img) * s.vol[j] ** 2
            tau_ij = 0.5 * (self.tau[i] + self.tau[j])
            f = tau_ij * (lam_i + lam_j).dot(s.kernel.f(r.norm()) * r)
        return j, f

    @ti.kernel
    def transport(self):
        """dm_s/dt of (P11) over interface-interface pairs, and each particle's total outflow."""
        self.transport_pass()

    @ti.func
    def transport_pass(self):
        nb, it = self.s.grid, self.s.interface
        for m in range(it.n_members[None]):
            i = it.members[m]
            rate, out = 0.0, 0.0
            for k in range(nb.count[i]):
                f = self.pair_flux(i, k)[1]
                rate += f
                out += ti.max(-f, 0.0)
            self.rate[i], self.outflow[i] = rate, out

    @ti.kernel
    def _limiters(self, dt: float) -> ti.i32:
        """psi_i = min(1, m_s,i / (dt outflow_i)): the share of its outflow a particle can pay this step."""
        return self.limiters_pass(dt)

    @ti.func
    def limiters_pass(self, dt):
        it = self.s.interface
        limited = 0
        for m in range(it.n_members[None]):
            i = it.members[m]
            share, out = 1.0, dt * self.outflow[i]
            if out > self.mass[i] and out > 0.0:  # no outflow (or dt = 0: refresh) keeps 1, not 0/0 at m_s < 0
                share = ti.max(self.mass[i], 0.0) / out
                limited += 1
            self.limiter[i] = share
        return limited

    @ti.kernel
    def _limited_rate(self):
        """Each pair flux scaled by its donor's limiter: still antisymmetric, so conservation is exact."""
        self.limited_rate_pass()

    @ti.func
    def limited_rate_pass(self):
        nb, it = self.s.grid, self.s.interface
        for m in range(it.n_members[None]):
            i = it.members[m]
            rate = 0.0
            for k in range(nb.count[i]):
                j, f = self.pair_flux(i, k)
                rate += f * (self.limiter[i] if f < 0.0 else self.limiter[j])
            self.rate[i] = rate

    @ti.func
    def grad_s_alpha(self, i):
        """Marangoni term (I - n n) grad alpha = alpha'(Gamma) (I - n n) grad Gamma."""
        n, g = self.s.interface.normal[i], self.grad_gamma[i]
        slope = self.isotherm(self.gamma[i])[1]
        result = slope * (g - g.dot(n) * n)
        if ti.static(not self.marangoni):
            result *= 0.0
        return result

    def advance(self, dt: float, substeps: int = 1, done: int = 0):
        """m_s += dt dm_s/dt in `substeps` equal sub-steps, each flux-limited where a particle would pay out
        more than it holds. The geometry (neighbours, normals, areas A_i) stays that of this fluid step; the
        first sub-step uses the rate refresh() computed, later ones recompute Gamma, grad Gamma and the rate.
        done: sub-steps already taken (the solver's fused step takes the first)."""
        sub, bulk = dt / substeps, self.s.bulk
        for k in range(done, substeps):
            if k > 0:
                self.rates()
                if bulk is not None:
                    bulk.substep_rates()
            if self._limiters(sub):
                self._limited_rate()
            if bulk is not None:
                bulk.exchange(sub)
            self._update(sub)
            if bulk is not None:
                bulk.bulk_update(sub)

    @ti.kernel
    def _update(self, dt: float):
        self.update_pass(dt)

    @ti.func
    def update_pass(self, dt):
        it = self.s.interface
        for m in range(it.n_members[None]):
            i = it.members[m]
            self.mass[i] += dt * self.rate[i]

    @ti.kernel
    def _measure(self) -> ti.types.vector(6, ti.f64):
        """(sum m_s, stranded m_s, Gamma_max, Gamma_min, alpha_min, sum A) returned in one launch. sum A over
        the band is the interface length (2D) or area (3D): |grad c| integrates to the unit colour jump."""
        s, it = self.s, self.s.interface
        self.totals[None].mass, self.totals[None].stranded, self.totals[None].area = 0.0, 0.0, 0.0
        self.totals[None].gamma_max, self.totals[None].gamma_min, self.totals[None].alpha_min = -1e30, 1e30, 1e30
        for i in range(s.n):
            if s.kind[i] == FLUID:
                self.totals[None].mass += self.mass[i]
                if it.has_normal[i]:
                    self.totals[None].area += it.area[i]
                    ti.atomic_max(self.totals[None].gamma_max, self.gamma[i])
                    ti.atomic_min(self.totals[None].gamma_min, self.gamma[i])
                    ti.atomic_min(self.totals[None].alpha_min, self.alpha[i])
                elif self.mass[i] != 0.0:
                    self.totals[None].stranded += self.mass[i]
        t = self.totals[None]
        return ti.Vector([t.mass, t.stranded, t.gamma_max, t.gamma_min, t.alpha_min, t.area], ti.f64)

    @ti.kernel
    def smoothed_max(self) -> ti.f64:
        """max over interface particles of the kernel-averaged concentration sum_j m_s,j W_ij / sum_j A_j W_ij
        (j over the interface neighbours and i itself): Gamma_max without the spikes of single band-edge
        particles whose small A_i makes m_s/A_i noisy. A diagnostic only, never used by the dynamics."""
        s, nb, it = self.s, self.s.grid, self.s.interface
        w0, result = s.kernel.w(0.0), -1e30
        for m in range(it.n_members[None]):
            i = it.members[m]
            mass, area = w0 * self.mass[i], w0 * it.area[i]
            for k in range(nb.count[i]):
                j, img, r = nb.pair(i, k)
                if it.has_normal[j]:
                    w = s.kernel.w(r.norm())
                    mass += w * self.mass[j]
                    area += w * it.area[j]
            if area > self.area_floor:
                ti.atomic_max(result, mass / area)
        return result

    def measure(self) -> dict:
        """Totals, extremes, and the mean concentration sum m_s / sum A (surface dilution lowers it), all of the
        current m_s: Gamma and alpha are brought up to date first (a step's last update comes after the rates
        that computed them, so they lag one sub-step; the dynamics recompute them before every use)."""
        self.concentration()
        values = self._measure()
        names = ("surfactant_mass", "surfactant_stranded", "gamma_max", "gamma_min", "alpha_min", "interface_area")
        out = {name: float(v) for name, v in zip(names, values)}
        out["gamma_mean"] = out["surfactant_mass"] / out["interface_area"] if out["interface_area"] > 0 else 0.0
        return out

    def rates(self):
        """Gamma and alpha, grad Gamma and the transport rate (P11) from the current m_s."""
        self.concentration()
        self.gradient()
        self.transport()
