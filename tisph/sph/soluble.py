"""Soluble surfactant: a bulk concentration C on the carrier phase, bulk diffusion, and Langmuir exchange with
the interface (docs/equations.md, SB, SX and SXT). Beyond the paper (its conclusion names the step; Adami, Hu &
Adams 2010, JCP 229:1909 treat adsorption).

- Bulk mass m_b,i on every fluid particle of a carrier phase; C_i = m_b,i / V_i. Advection is the particles'.
- Bulk diffusion (SB), the Cleary & Monaghan (1999) pair form over carrier pairs of one phase:
    dm_b,i/dt = sum_j 2 D_b V_i V_j (C_i - C_j) F_ij,  F_ij = (dW/dr)/r <= 0,
  antisymmetric in i <-> j, so it conserves sum m_b; no pair crosses the interface or touches a wall (no flux
  there but the exchange). An explicit step of this graph Laplacian keeps C >= 0 while
  dt 2 D_b sum_j V_j |F_ij| <= 1 (numerics.soluble_dts takes half of that on the lattice). The first
  sub-step's terms are summed in the fluid force pass (tisph/sph/fluid.py), which has F_ij at hand; later sub-steps
  run diffusion_pass with the same terms in the same order.
- Exchange (SX), Langmuir kinetics j = k_a C_s (Gamma_inf - Gamma) - k_d Gamma per unit area, pair by pair
  between an interface particle i and each carrier particle j in reach (and i itself if it is a carrier),
  with weights w_ij = W_ij V_j / S_i, S_i = sum_j W_ij V_j over those carriers (sum_j w_ij = 1):
    f_ij = w_ij [A_i k_a C_j max(Gamma_inf - Gamma_i, 0) - k_d max(m_s,i, 0)]   (to m_s,i, from m_b,j),
  so sum_j f_ij = A_i j_i with C_s,i = sum_j w_ij C_j, the kernel average of the bulk next to the interface.
  Adsorption stops at saturation (Gamma_i >= Gamma_inf); k_d m_s,i = k_d Gamma_i A_i. Each pair term is added
  to one side and taken from the other with the same value, so sum m_b + sum m_s is conserved to round-off.
- Positivity (flux-corrected transport on the net pair flux, as FL in tisph/sph/surfactant.py): f_ij > 0 is paid by
  carrier j and scaled by its limiter psi_j (the share of its outflow sum_i max(f_ij, 0) that m_b,j plus this
  step's diffusion can pay), f_ij < 0 by interface particle i and scaled by its surface limiter, whose
  outflow includes sum_j max(-f_ij, 0). Both scalings keep the pair conservative; near equilibrium the net
  pair fluxes are small and no limiter acts.
- Time step (SXT): the explicit exchange relaxes the interface at k_a C_s + k_d with the bulk held fixed, and a
  carrier next to the interface, which holds about dx C per unit area (not h_a C), at k_a (Gamma_inf - Gamma)
  sum_i A_i W_ij / S_i ~ 1/dx: 7-15x faster at the defaults, h_a = R and R/dx 10-20. Their sum bounds every
  rate of the linearised exchange, and its inverse is the exchange's sub-step limit (numerics.soluble_dts),
  with the carriers' sum taken on the lattice (lattice_carrier_sum). Past it an explicit sub-step overshoots,
  and past twice it the exchange between Gamma and the first carriers oscillates, which the limiters clamp
  into a cycle (carriers at C = 0, Gamma 0.4-1.2 Gamma0) that neither positivity nor conservation notices.
- All of it compiles only for a scene with a soluble surfactant (Solver.has_bulk, ti.static).
"""
import numpy as np
import taichi as ti

from tisph.model.setup import FLUID
from tisph.model.soluble import SolubleModel


@ti.data_oriented
class BulkTerms:
    def __init__(self, sim, model: SolubleModel):
        self.s, self.model = sim, model
        n, real = sim.n, sim.real
        self.mass = ti.field(real, n)  # m_b, kept in cell order with the particles
        self.conc = ti.field(real, n)  # C = m_b / V on carriers, 0 elsewhere
        self.rate = ti.field(real, n)  # dm_b/dt
        self.ads_out = ti.field(real, n)  # a carrier's outflow to the interface, sum_i max(f_ij, 0)
        self.limiter = ti.field(real, n)  # psi_j of a carrier with exchange partners
        self.weight = ti.field(real, n)  # S_i of an interface particle (0: no carrier in reach, no exchange)
        self.adsorb = ti.field(real, n)  # A_i k_a max(Gamma_inf - Gamma_i, 0) / S_i
        self.desorb = ti.field(real, n)  # k_d max(m_s,i, 0) / S_i: f_ij = W_ij V_j (adsorb_i C_j - desorb_i)
        self.code = ti.field(ti.i32, n)  # phase + 1 on a carrier, 0 elsewhere: a diffusion pair has equal codes
        self.paired = ti.field(ti.i32, n)  # 1 on a carrier with an interface particle in reach (or itself one)
        self.partners = ti.field(ti.i32, n)  # those carriers, compacted
        self.n_partners = ti.field(ti.i32, ())
        n_phase = len(sim.setup.phases)
        self.carries = ti.field(ti.i32, n_phase)
        self.carries.from_numpy(np.array([int(p in model.carriers) for p in range(n_phase)], dtype=np.int32))
        self.coef = ti.Struct.field({"D_b": real, "k_a": real, "k_d": real, "gamma_inf": real}, shape=())
        self.totals = ti.Struct.field({"mass": real, "volume": real, "c_max": real, "c_min": real}, shape=())
        self.set_coefficients(model)

    def set_coefficients(self, model: SolubleModel):
        c = self.coef[None]
        c.D_b, c.k_a, c.k_d, c.gamma_inf = model.bulk_diffusivity, model.k_a, model.k_d, model.gamma_inf
        self.model = model

    @ti.func
    def carrier(self, i):
        return self.s.kind[i] == FLUID and self.carries[self.s.phase[i]] != 0

    @ti.kernel
    def seed(self, c_init: ti.types.ndarray()):
        """m_b = C_init V on carrier particles (particle-id ordered initial C)."""
        for i in range(self.s.n):
            self.mass[i] = 0.0
            if self.carrier(i):
                self.mass[i] = c_init[self.s.pid[i]] * self.s.vol[i]

    # ---- rates ---------------------------------------------------------------------------------
    @ti.func
    def concentration_pass(self):
        for i in range(self.s.n):
            carrier = self.carrier(i)
            self.conc[i] = self.mass[i] / self.s.vol[i] if carrier else 0.0
            self.code[i] = self.s.phase[i] + 1 if carrier else 0
            self.paired[i] = 0

    @ti.func
    def exchange_pass(self):
        """S_i and the exchange coefficients of every interface particle; its outgoing pair fluxes
        sum_j max(-f_ij, 0) join its surface outflow (for the limiter FL). Marks its carriers as paired (every
        writer writes 1: the result does not depend on the order)."""
        s, nb, it, sf = self.s, self.s.grid, self.s.interface, self.s.surfactant
        c = self.coef[None]
        for m in range(it.n_members[None]):
            i = it.members[m]
            ads = it.area[i] * c.k_a * ti.max(c.gamma_inf - sf.gamma[i], 0.0)
            des = c.k_d * ti.max(sf.mass[i], 0.0)
            total, out = 0.0, 0.0
            if self.code[i] != 0:
                total += s.kernel.w(0.0) * s.vol[i]
                out += s.kernel.w(0.0) * s.vol[i] * ti.max(des - ads * self.conc[i], 0.0)
                self.paired[i] = 1
            for k in range(nb.count[i]):
                j, img, r = nb.pair(i, k)
                if self.code[j] != 0:
                    w_v = s.kernel.w(r.norm()) * s.vol[j]
                    total += w_v
                    out += w_v * ti.max(des - ads * self.conc[j], 0.0)
                    self.paired[j] = 1
            if total > 0.0:
                ads, des = ads / total, des / total
                sf.outflow[i] += out / total
            else:
                ads, des = 0.0, 0.0
            self.weight[i], self.adsorb[i], self.desorb[i] = total, ads, des

    @ti.func
    def pair_exchange(self, i, j, w_v):
        """f_ij of (SX) for interface particle i and carrier j (weight W_ij V_j), without limiters."""
        return w_v * (self.adsorb[i] * self.conc[j] - self.desorb[i])

    @ti.func
    def limited_exchange(self, i, j, w_v):
        """f_ij scaled by its donor's limiter: carrier j when f_ij > 0, interface particle i otherwise."""
        f = self.pair_exchange(i, j, w_v)
        return f * (self.limiter[j] if f > 0.0 else self.s.surfactant.limiter[i])

    @ti.func
    def diffusion_term(self, i, j, f):
        """V_j (C_i - C_j) F_ij for a carrier pair of one phase, else 0 (f = F_ij = (dW/dr)/r)."""
        term = 0.0
        if self.code[j] == self.code[i] and self.code[i] != 0:
            term = self.s.vol[j] * (self.conc[i] - self.conc[j]) * f
        return term

    @ti.func
    def diffusion_rate(self, i, terms):
        """dm_b,i/dt of (SB) from the sum of i's diffusion terms: 2 D_b V_i sum_j V_j (C_i - C_j) F_ij. The
        fluid's force pass adds the terms in its own pair loop (tisph/sph/fluid.py), which has F_ij at hand: the first
        sub-step's diffusion costs no pass of its own."""
        return 2.0 * self.coef[None].D_b * self.s.vol[i] * terms

    @ti.func
    def diffusion_pass(self):
        """The diffusion rate alone, for the surfactant sub-steps after the first (the same terms, in the
        same order, as the force pass, with its F = Kernel.f: finite where a particle on a mirror plane meets
        its own image at r = 0, and (dW/dr)/r to the bit elsewhere)."""
        s, nb = self.s, self.s.grid
        for i in range(s.n):
            if self.code[i] != 0:
                terms = 0.0
                for k in range(nb.count[i]):
                    j, img, r = nb.pair(i, k)
                    terms += self.diffusion_term(i, j, s.kernel.f(r.norm()))  # F(0) at i's own mirror image
                self.rate[i] = self.diffusion_rate(i, terms)

    @ti.func
    def partners_pass(self):
        """Each paired carrier's outflow to the interface, sum_i max(f_ij, 0), and the list of them."""
        self.n_partners[None] = 0
        for i in range(self.s.n):
            if self.paired[i]:
                self.ads_out[i] = self.carrier_sum(i, False)
                self.partners[ti.atomic_add(self.n_partners[None], 1)] = i

    @ti.func
    def carrier_sum(self, j, limited: ti.template()):
        """Over carrier j's interface partners i (and j itself if it is one): sum_i f_ij scaled by the donors'
        limiters (limited), else j's outflow sum_i max(f_ij, 0)."""
        s, nb, it = self.s, self.s.grid, self.s.interface
        total = 0.0
        if it.has_normal[j] and self.weight[j] > 0.0:
            total += self.carrier_term(j, j, s.kernel.w(0.0) * s.vol[j], limited)
        for k in range(nb.count[j]):
            i, img, r = nb.pair(j, k)
            if it.has_normal[i] and self.weight[i] > 0.0:
                total += self.carrier_term(i, j, s.kernel.w(r.norm()) * s.vol[j], limited)
        return total

    @ti.func
    def carrier_term(self, i, j, w_v, limited: ti.template()):
        term = 0.0
        if ti.static(limited):
            term = self.limited_exchange(i, j, w_v)
        else:
            term = ti.max(self.pair_exchange(i, j, w_v), 0.0)
        return term

    @ti.kernel
    def bulk_concentration(self):
        """C and the carrier codes (before the force pass, which adds the diffusion)."""
        self.concentration_pass()

    @ti.kernel
    def coefficients(self):
        """The exchange coefficients and the paired carriers (after SurfactantTerms.rates)."""
        self.exchange_pass()
        self.partners_pass()

    @ti.kernel
    def substep_rates(self):
        """Everything a sub-step after the first needs from the current m_b and m_s (after
        SurfactantTerms.rates): C, the diffusion rate, the exchange coefficients."""
        self.concentration_pass()
        self.diffusion_pass()
        self.exchange_pass()
        self.partners_pass()

    # ---- the limited exchange and the update ---------------------------------------------------
    @ti.func
    def limiters_pass(self, dt):
        """psi_j = min(1, (m_b,j + dt diffusion) / (dt outflow)); diffusion alone keeps m_b >= 0 (its dt limit).
        No outflow (or dt = 0, as in Solver.refresh) leaves psi_j = 1: m_b,j + dt diffusion may be negative by
        round-off there, and the quotient would be 0/0."""
        limited = 0
        for m in range(self.n_partners[None]):
            j = self.partners[m]
            share, avail, out = 1.0, self.mass[j] + dt * self.rate[j], dt * self.ads_out[j]
            if out > avail and out > 0.0:
                share = ti.max(avail, 0.0) / out
                limited += 1
            self.limiter[j] = share
        return limited

    @ti.func
    def surface_gain_pass(self):
        """dm_s,i/dt += sum_j f_ij over i's carriers (and i itself)."""
        s, nb, it, sf = self.s, self.s.grid, self.s.interface, self.s.surfactant
        for m in range(it.n_members[None]):
            i = it.members[m]
            if self.weight[i] > 0.0:
                gain = 0.0
                if self.code[i] != 0:
                    gain += self.limited_exchange(i, i, s.kernel.w(0.0) * s.vol[i])
                for k in range(nb.count[i]):
                    j, img, r = nb.pair(i, k)
                    if self.code[j] != 0:
                        gain += self.limited_exchange(i, j, s.kernel.w(r.norm()) * s.vol[j])
                sf.rate[i] += gain

    @ti.func
    def bulk_loss_pass(self):
        """dm_b,j/dt -= sum_i f_ij over j's interface partners (and j itself): the same pair values."""
        for m in range(self.n_partners[None]):
            j = self.partners[m]
            self.rate[j] -= self.carrier_sum(j, True)

    @ti.func
    def update_pass(self, dt):
        for i in range(self.s.n):
            if self.carrier(i):
                self.mass[i] += dt * self.rate[i]

    @ti.kernel
    def exchange(self, dt: float):
        """The limited exchange of one sub-step dt (after the surface limiters), into both rates."""
        self.limiters_pass(dt)
        self.surface_gain_pass()
        self.bulk_loss_pass()

    @ti.kernel
    def bulk_update(self, dt: float):
        self.update_pass(dt)

    # ---- measurements --------------------------------------------------------------------------
    @ti.kernel
    def _measure(self) -> ti.types.vector(4, ti.f64):
        """(sum m_b, carrier volume, C_max, C_min) in one launch."""
        self.totals[None].mass, self.totals[None].volume = 0.0, 0.0
        self.totals[None].c_max, self.totals[None].c_min = -1e30, 1e30
        for i in range(self.s.n):
            if self.carrier(i):
                c = self.mass[i] / self.s.vol[i]
                self.totals[None].mass += self.mass[i]
                self.totals[None].volume += self.s.vol[i]
                ti.atomic_max(self.totals[None].c_max, c)
                ti.atomic_min(self.totals[None].c_min, c)
        t = self.totals[None]
        return ti.Vector([t.mass, t.volume, t.c_max, t.c_min], ti.f64)

    def measure(self) -> dict:
        """bulk_mass, bulk_volume, bulk_c_max/min and bulk_c_mean = sum m_b / sum V over the carriers."""
        names = ("bulk_mass", "bulk_volume", "bulk_c_max", "bulk_c_min")
        out = {name: float(v) for name, v in zip(names, self._measure())}
        out["bulk_c_mean"] = out["bulk_mass"] / out["bulk_volume"] if out["bulk_volume"] > 0 else 0.0
        return out
