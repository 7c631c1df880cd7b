"""The solver: Taichi fields for a scene's particles, and step() = one velocity-Verlet step.

Three tiers of data (docs/architecture.md): compile-time options read with ti.static (dimension, walls, mirror axis,
viscosity contrast); hot-swappable scalars in the 0-D struct field `live` (changed between steps only);
per-particle data in fields kept in cell order. The solver knows nothing about files or pictures:
`snapshot()` hands out numpy arrays ordered by particle id.
"""

import math
import os

import numpy as np
import taichi as ti

from tisph.model.numerics import EOS_EXPONENT, Numerics
from tisph.model.params import InputError
from tisph.model.setup import FLUID, WALL, Setup
from tisph.sph.boundary import ShearBox
from tisph.sph.fluid import FluidTerms
from tisph.sph.interface import InterfaceTerms
from tisph.sph.kernel import Kernel
from tisph.sph.neighbors import NeighbourGrid
from tisph.sph.soluble import BulkTerms
from tisph.sph.surfactant import SurfactantTerms

ARCHS = ("cpu", "cuda", "vulkan", "metal")
SPIRV_ARCHS = ("vulkan", "metal")  # Taichi's SPIR-V backends: f32 only (tests/test_vulkan.py shows why)
PRECISIONS = ("f32", "f64")


def check_backend(arch: str, precision: str | None) -> str:
    """The precision a run on arch takes (f32 on the SPIR-V backends, f64 elsewhere, when none is given);
    InputError for an unknown arch or precision and for f64 on a SPIR-V backend."""
    if arch not in ARCHS:
        raise InputError(f"--arch {arch}: allowed one of {', '.join(ARCHS)}")
    precision = precision or ("f32" if arch in SPIRV_ARCHS else "f64")
    if precision not in PRECISIONS:
        raise InputError(f"--precision {precision}: allowed one of {', '.join(PRECISIONS)}")
    if arch in SPIRV_ARCHS and precision == "f64":  # tests/test_vulkan.py has the reproducer
        raise InputError(f"--arch {arch} --precision f64: not supported: Taichi 1.7's SPIR-V backend packs f64 "
                         "fields without 8-byte alignment (they overwrite neighbouring fields) and has no f64 pow or "
                         f"exp; use --precision f32 on {arch}, or f64 on cpu or cuda")
    return precision
SPEED_LIMIT_MACH = 1.0  # stop when |v|max exceeds this many sound speeds (of the densest phase)
GAMMA_CHECK_EVERY = 10  # steps between surfactant positivity checks (an O(N) reduction)
ROUND_OFF_ULPS = 1000  # Gamma or C below -1000 eps(precision) of its maximum is negative beyond round-off: the
# flux limiters (FL) keep every m_s and m_b >= 0 up to the rounding of their updates


def init_taichi(arch: str = "cpu", precision: str = "f64", **kwargs) -> str:
    """ti.init with an explicit backend (never ti.gpu: it can segfault on machines without one). Returns the
    backend Taichi actually started (e.g. 'x64' when 'cuda' fell back to the CPU)."""
    os.environ.setdefault("TI_SKIP_VERSION_CHECK", "ON")
    real = {"f32": ti.f32, "f64": ti.f64}[precision]
    ti.init(arch=getattr(ti, arch), default_fp=real, default_ip=ti.i32, log_level=ti.WARN, **kwargs)
    return ti.lang.impl.current_cfg().arch.name


class NumericalFailure(RuntimeError):
    """The state is no longer physical (NaN/Inf, wall escape, density error past the bound, speed above the
    sound speed, negative surfactant concentration): exit code 3. The message starts with the check's name."""


@ti.data_oriented
class Solver:
    def __init__(self, setup: Setup, numerics: Numerics, density_error_bound: float = 0.1,
                 curvature: str = "tangential", fused: bool = True):
        """fused: each step is one kernel launch (_cycle); False: one launch per stage (for the kernel
        profiler's per-stage times; the same arithmetic, bitwise: tests/test_fused.py)."""
        self.setup, self.numerics, self.fused = setup, numerics, fused
        self.dim, self.n = setup.dim, len(setup.x)
        self.real = ti.lang.impl.get_runtime().default_fp
        self.has_walls = "wall" in setup.axes
        etas = [p.eta for p in setup.phases]
        self.viscosity_contrast = max(etas) != min(etas)
        self.surface_tension = setup.alpha > 0 and len(setup.phases) > 1
        self.density_error_bound = density_error_bound
        self.kernel = Kernel(self.dim, numerics.h, setup.kernel)
        self._allocate()
        wall_thickness = self._wall_layers() * setup.dx
        self.grid = NeighbourGrid(self.dim, self.n, setup.box_lo, setup.box_hi, setup.axes, numerics.support,
                                  wall_thickness, setup.dx, self.x, self.kind, self.kernel,
                                  self.phase if self.surface_tension else None)
        self.state_fields = {"x": self.x, "v": self.v, "acc": self.acc, "phase": self.phase, "kind": self.kind,
                             "pid": self.pid}  # everything a restart needs, in memory (cell) order
        self.fluid, self.box = FluidTerms(self), ShearBox(self)
        self.interface = InterfaceTerms(self, curvature) if self.surface_tension else None
        self.surfactant, self.bulk = None, None
        self.has_surfactant = self.surface_tension and setup.surfactant is not None
        self.has_bulk = self.has_surfactant and setup.surfactant.soluble is not None
        if self.has_surfactant:
            self.surfactant = SurfactantTerms(self, setup.surfactant)
            self.state_fields["surfactant_mass"] = self.surfactant.mass
        if self.has_bulk:
            self.bulk = BulkTerms(self, setup.surfactant.soluble)
            self.state_fields["bulk_mass"] = self.bulk.mass
        self.grid.register(*self.state_fields.values())
        self._load(setup)
        self.t, self.steps = 0.0, 0
        self.refresh()
        if self.surfactant is not None:
            self.surfactant.seed(np.ascontiguousarray(setup.initial_gamma(), dtype=np.float64))
            if self.bulk is not None:
                self.bulk.seed(np.ascontiguousarray(setup.initial_concentration(), dtype=np.float64))
            self.refresh()
        self.flags = self._read_flags()

    # ---- construction --------------------------------------------------------------------------
    def _wall_layers(self) -> int:
        walls = self.setup.kind == WALL
        if not walls.any():
            return 0
        z = self.setup.x[walls, -1]
        return int(round((z.max() - self.setup.box_hi[-1]) / self.setup.dx + 0.5))

    def _allocate(self):
        n, d, real = self.n, self.dim, self.real
        self.x, self.v, self.acc = (ti.Vector.field(d, real, n) for _ in range(3))
        self.v_visc = ti.Vector.field(d, real, n)  # what (P9) sees: v, the no-slip extrapolation for walls
        self.rho, self.vol, self.p = (ti.field(real, n) for _ in range(3))
        self.phase, self.kind, self.pid = (ti.field(ti.i32, n) for _ in range(3))
        n_phase = len(self.setup.phases)
        self.rho0, self.mass, self.eta = (ti.field(real, n_phase) for _ in range(3))
        self.live = ti.Struct.field({"u_wall": real, "p0": real, "b": real, "alpha": real}, shape=())
        self.stats = ti.Struct.field({"density_error": real, "v_max_sq": real, "bad": ti.i32, "escaped": ti.i32,
                                      "kinetic": real, "momentum": ti.types.vector(d, real)}, shape=())

    def _load(self, st: Setup):
        self.x.from_numpy(st.x.astype(np.float64))
        self.v.from_numpy(st.v.astype(np.float64))
        self.phase.from_numpy(st.phase.astype(np.int32))
        self.kind.from_numpy(st.kind.astype(np.int32))
        self.pid.from_numpy(np.arange(self.n, dtype=np.int32))
        self.rho0.from_numpy(np.array([p.rho0 for p in st.phases]))
        self.mass.from_numpy(self.initial_masses())
        self.eta.from_numpy(np.array([p.eta for p in st.phases]))
        num = self.numerics
        self.set_live(u_wall=st.u_wall, p0=num.p0, b=num.b, alpha=st.alpha)

    def initial_masses(self) -> np.ndarray:
        """m_k = rho_k dx^d with rho_k from the inverted EOS (P3) at the phase's initial pressure, so a drop
        starts with its Laplace jump instead of building it through acoustic waves."""
        num, dv = self.numerics, self.setup.dx**self.dim
        return np.array([p.rho0 * ((num.rest_pressure + p.pressure - num.b) / num.p0) ** (1 / EOS_EXPONENT) * dv
                         for p in self.setup.phases])

    def retune(self, setup: Setup, numerics: Numerics):
        """Take the live scalars of a rebuilt set-up (same particles): viscosities, wall speed, surface
        tension, surfactant coefficients, EOS constants and dt limits. Raises InputError for changes that
        would need other compiled kernels."""
        etas = [p.eta for p in setup.phases]
        if not self.viscosity_contrast and max(etas) != min(etas):
            raise InputError("parameter 'viscosity_ratio' can change while running only if the run started with "
                             "viscosity_ratio != 1 (the viscosity-contrast kernel is not compiled otherwise)")
        if (setup.alpha > 0) != (self.setup.alpha > 0):
            raise InputError("surface tension cannot be switched on or off while running")
        self.eta.from_numpy(np.array(etas))
        self.set_live(u_wall=setup.u_wall, p0=numerics.p0, b=numerics.b, alpha=setup.alpha)
        if self.has_surfactant:
            self.surfactant.set_coefficients(setup.surfactant)
        if self.has_bulk:
            self.bulk.set_coefficients(setup.surfactant.soluble)
        self.numerics, self.setup = numerics, setup

    def set_live(self, **values):
        """Write hot-swappable scalars into the `live` field (u_wall, p0, b, alpha). The dt limits follow the
        set-up, so a physical change goes through retune() (LiveParameters.set), which calls this."""
        for key, value in values.items():
            setattr(self.live[None], key, value)

    # ---- the algorithm -------------------------------------------------------------------------
    def refresh(self):
        """Everything that follows from positions: cell order, neighbour lists, density, walls, forces (and
        the interface and surfactant rates): one launch of _cycle that does not move (dt = 0)."""
        if self.fused:
            flags = self._cycle(0.0, 0.0, 0)
            self.grid.check_capacity(int(flags[4]))
        else:
            self.refresh_staged()

    def refresh_staged(self):
        """refresh() as one kernel launch per stage (each its own profiler entry: benchmarks/throughput.py)."""
        self.grid.sort()
        self.grid.build()
        self.fluid.density()
        if self.has_walls:
            self.box.walls()
        if self.bulk is not None:
            self.bulk.bulk_concentration()
        self.fluid.forces()  # with the bulk diffusion rate of a soluble surfactant
        if self.surface_tension:
            self.interface.colour_gradient()
            if self.surfactant is not None:
                self.surfactant.hand_over()
                self.surfactant.rates()  # Gamma, alpha, grad Gamma, dm_s/dt
                if self.bulk is not None:
                    self.bulk.coefficients()  # the exchange of a soluble surfactant
            self.interface.curvature_and_force()

    def step(self):
        """One velocity-Verlet step:
        1. half kick v += dt/2 a and drift x += dt v (walls move with the wall speed), wrap/reflect;
        2. sort by cell (parallel counting sort) and rebuild the neighbour lists, with the kernel sums of (P7)
           and the fluid particles that see another phase in the same pass;
        3. density (P7), pressure (P3), wall state (Adami et al. 2012);
        4. accelerations (P8, P9); colour gradient, curvature and surface force (P10) if the scene has one;
        5. half kick v += dt/2 a; surfactant transport (P11), with a soluble surfactant also bulk diffusion (SB)
           and exchange (SX), in sub-steps within their limits; check the state.
        """
        dt = self.next_dt()
        substeps = self.numerics.surfactant_substeps(dt) if self.surfactant is not None else 1
        if self.fused:  # steps 1-5 and the first surfactant sub-step in one launch (_cycle)
            flags = self._cycle(dt, dt / substeps, 1)
            self.grid.check_capacity(int(flags[4]))
            if substeps > 1:
                self.surfactant.advance(dt, substeps, done=1)
            self.flags = flags[:4]
        else:
            self._kick_drift(dt)
            self.refresh_staged()
            self._kick(dt)
            if self.surfactant is not None:
                self.surfactant.advance(dt, substeps)
            self.flags = self._read_flags()
        self.t += dt
        self.steps += 1
        self.check()
        return dt

    @ti.kernel
    def _cycle(self, dt: float, sub: float, moving: ti.i32) -> ti.types.vector(5, ti.f64):
        """One step of step()'s docstring in one kernel: the stages' passes in order, each top-level loop a
        parallel task of its own (the per-stage kernels launched one by one cost ~18 launches a step, as much
        as the work at a few thousand particles: benchmarks/interactive.py). moving = 0: refresh() (no kick,
        no drift, the surfactant sub-step of length 0). Returns the flags of _read_flags and the neighbour
        count for the capacity check."""
        self.kick_drift_pass(dt, moving)
        self.grid.bin_pass()
        self.grid.permute_pass()
        self.grid.build_pass()
        self.fluid.density_pass()
        if ti.static(self.has_walls):
            self.box.walls_pass()
        if ti.static(self.has_bulk):
            self.bulk.concentration_pass()
        self.fluid.forces_pass()  # with the bulk diffusion rate of a soluble surfactant
        if ti.static(self.surface_tension):
            self.interface.colour_gradient_pass()
            if ti.static(self.has_surfactant):
                self.surfactant.hand_over_pass()
                self.surfactant.concentration_pass()
                self.surfactant.gradient_pass()
                self.surfactant.transport_pass()
                if ti.static(self.has_bulk):
                    self.bulk.exchange_pass()
                    self.bulk.partners_pass()
            self.interface.curvature_and_force_pass()
        self.kick_pass(dt, moving)
        if ti.static(self.has_surfactant):
            self.surfactant.limiters_pass(sub)
            self.surfactant.limited_rate_pass()  # = the plain rate where no limiter acts (factor 1.0 exactly)
            if ti.static(self.has_bulk):
                self.bulk.limiters_pass(sub)
                self.bulk.surface_gain_pass()
                self.bulk.bulk_loss_pass()
            self.surfactant.update_pass(sub)
            if ti.static(self.has_bulk):
                self.bulk.update_pass(sub)
        st = self.stats[None]
        return ti.Vector([st.v_max_sq, st.bad, st.escaped, st.density_error, self.grid.max_count[None]], ti.f64)

    def v_max(self) -> float:
        """The speed that sets the next time step: |v|max of the last step (at the start, at least the walls')."""
        v_max = float(np.sqrt(max(self.flags[0], 0.0)))
        return max(v_max, abs(self.setup.u_wall)) if self.steps == 0 else v_max

    def next_dt(self) -> float:
        return self.numerics.dt(self.v_max(), self.alpha_max())

    def alpha_max(self) -> float:
        """The largest surface tension that can occur (alpha_hat with surfactant, for the dt limit)."""
        if self.surfactant is not None:
            return self.setup.surfactant.alpha_hat
        return self.setup.alpha

    @ti.kernel
    def _read_flags(self) -> ti.types.vector(4, ti.f64):
        """(|v|max^2, non-finite count, wall escapes, density error) in one launch: reading a 0-D struct
        field member from Python costs about as much as a kernel launch per member."""
        st = self.stats[None]
        return ti.Vector([st.v_max_sq, st.bad, st.escaped, st.density_error], ti.f64)

    @ti.kernel
    def _kick_drift(self, dt: float):
        self.kick_drift_pass(dt, 1)

    @ti.func
    def kick_drift_pass(self, dt, moving):
        if moving:
            self.stats[None].escaped = 0
        for i in range(self.n):
            if moving:
                if self.kind[i] == FLUID:
                    self.v[i] += 0.5 * dt * self.acc[i]
                else:
                    self.v[i] = self.box.wall_velocity(self.x[i])
                self.x[i] += dt * self.v[i]
                self.box.confine(i)
                if ti.static(self.has_walls):
                    z = self.x[i][self.dim - 1]
                    if self.kind[i] == FLUID and (z < self.grid.lo[self.dim - 1] or z > self.grid.hi[self.dim - 1]):
                        self.stats[None].escaped += 1

    @ti.kernel
    def _kick(self, dt: float):
        self.kick_pass(dt, 1)

    @ti.func
    def kick_pass(self, dt, moving):
        if moving:
            self.stats[None].v_max_sq = 0.0
            self.stats[None].bad = 0
        for i in range(self.n):
            if moving and self.kind[i] == FLUID:
                self.v[i] += 0.5 * dt * self.acc[i]
                speed_sq = self.v[i].norm_sqr()
                if not speed_sq < 1e30:  # NaN or Inf
                    self.stats[None].bad += 1
                ti.atomic_max(self.stats[None].v_max_sq, speed_sq)

    def check(self):
        """Stop with NumericalFailure, naming the check, the step and the time. Every step: NaN/Inf velocity,
        particles through a wall, |v|max above the sound speed, density error past the bound (all from 0-D
        fields the kernels already filled); every GAMMA_CHECK_EVERY steps with surfactant: Gamma negative
        beyond round-off or its total not finite, and the same for the bulk C with a soluble one."""
        v_max_sq, bad, escaped, density_error = self.flags
        where = f"at step {self.steps}, t = {self.t:.6g}"
        if bad:
            raise NumericalFailure(f"non-finite check: non-finite velocity on {int(bad)} particles {where}")
        if escaped:
            raise NumericalFailure(f"wall check: {int(escaped)} fluid particles passed through a wall {where}")
        v_max, limit = float(np.sqrt(max(v_max_sq, 0.0))), self.speed_limit()
        if v_max > limit:
            raise NumericalFailure(f"speed check: |v|max = {v_max:.4g} exceeds the sound speed {limit:.4g} "
                                   f"({v_max / self.setup.velocity_scale:.3g} x the flow scale "
                                   f"{self.setup.velocity_scale:g}; WCSPH is invalid there) {where}")
        if density_error > self.density_error_bound:
            raise NumericalFailure(f"density check: density error {density_error:.3g} exceeds the bound "
                                   f"{self.density_error_bound:g} {where}")
        if self.has_surfactant and self.steps % GAMMA_CHECK_EVERY == 0:
            totals = self.surfactant.measure()
            self.check_concentration("concentration Gamma", totals["surfactant_mass"], totals["gamma_min"],
                                     totals["gamma_max"], where)
            if self.has_bulk:
                bulk = self.bulk.measure()
                self.check_concentration("bulk concentration C", bulk["bulk_mass"], bulk["bulk_c_min"],
                                         bulk["bulk_c_max"], where)

    def check_concentration(self, name: str, total: float, low: float, high: float, where: str):
        """NumericalFailure when the total mass is not finite (a NaN anywhere) or the smallest concentration is
        negative beyond round-off (ROUND_OFF_ULPS)."""
        eps = float(np.finfo(np.float32 if self.real == ti.f32 else np.float64).eps)
        if not np.isfinite(total):
            raise NumericalFailure(f"surfactant check: non-finite {name} (its total is {total}) {where}")
        if not low >= -ROUND_OFF_ULPS * eps * max(high, 0.0):
            raise NumericalFailure(f"surfactant check: negative {name}_min = {low:.3g} {where}")

    def speed_limit(self) -> float:
        """|v|max allowed: the design sound speed sqrt(c^2) of the Morris scale analysis, >= U / sqrt(delta)
        (10 U at delta = 1 %), i.e. the sound speed of the densest phase (lighter phases are faster)."""
        return SPEED_LIMIT_MACH * min(self.numerics.sound_speed)

    # ---- measurements --------------------------------------------------------------------------
    @ti.kernel
    def _measure(self):
        self.stats[None].kinetic = 0.0
        self.stats[None].momentum = ti.Vector.zero(self.real, self.dim)
        for i in range(self.n):
            if self.kind[i] == FLUID:
                m = self.mass[self.phase[i]]
                self.stats[None].kinetic += 0.5 * m * self.v[i].norm_sqr()
                self.stats[None].momentum += m * self.v[i]

    def measure(self) -> dict:
        """Global diagnostics of the current state."""
        self._measure()
        st = self.stats[None]
        out = {"kinetic_energy": float(st.kinetic), "max_speed": float(np.sqrt(st.v_max_sq)),
               "density_error_max": float(st.density_error), "momentum": np.array(st.momentum.to_numpy())}
        if self.surfactant is not None:
            out.update(self.surfactant.measure())
            out["gamma_max_smooth"] = float(self.surfactant.smoothed_max())
        if self.bulk is not None:
            out.update(self.bulk.measure())
            out["surfactant_total"] = self.surfactant_total()
        return out

    def surfactant_total(self) -> float:
        """sum m_s + sum m_b over the fluid, summed exactly (math.fsum): what SB and SX conserve to round-off.
        The parallel sums of measure() carry ~1e-14 of reduction noise at 10^4 particles; this does not."""
        fluid = self.kind.to_numpy() == FLUID
        return math.fsum(self.surfactant.mass.to_numpy()[fluid]) + math.fsum(self.bulk.mass.to_numpy()[fluid])

    def state(self) -> dict:
        """The full state in memory order: with load_state, a restart continues bitwise identically."""
        out = {name: f.to_numpy() for name, f in self.state_fields.items()}
        return out | {"t": np.float64(self.t), "steps": np.int64(self.steps),
                      "v_max_sq": np.float64(self.stats[None].v_max_sq)}

    def load_state(self, state: dict):
        """Restore a state() taken from a solver of the same set-up (same particle count and options)."""
        missing = set(self.state_fields) - set(state)
        if missing or len(state["x"]) != self.n:
            raise ValueError(f"state does not fit this run (missing {sorted(missing)}, {len(state['x'])} particles)")
        for name, f in self.state_fields.items():
            f.from_numpy(np.asarray(state[name]))
        self.t, self.steps = float(state["t"]), int(state["steps"])
        self.stats[None].v_max_sq = float(state["v_max_sq"])
        self.flags = self._read_flags()

    def snapshot(self) -> dict:
        """numpy copies of the particle data, ordered by particle id (stable across steps); Gamma, alpha and
        the bulk C of the current masses (brought up to date first: the dynamics recompute them before use)."""
        if self.surfactant is not None:
            self.surfactant.concentration()
        if self.bulk is not None:
            self.bulk.bulk_concentration()
        order = np.argsort(self.pid.to_numpy())
        fields = {"x": self.x, "v": self.v, "phase": self.phase, "kind": self.kind, "rho": self.rho,
                  "p": self.p, "vol": self.vol, "acc": self.acc}
        if self.surface_tension:
            it = self.interface
            fields |= {"normal": it.normal, "curvature": it.curvature, "area": it.area, "has_normal": it.has_normal}
        if self.surfactant is not None:
            sf = self.surfactant
            fields |= {"surfactant_mass": sf.mass, "gamma": sf.gamma, "alpha": sf.alpha}
        if self.bulk is not None:
            fields |= {"bulk_mass": self.bulk.mass, "bulk_concentration": self.bulk.conc}
        out = {name: f.to_numpy()[order] for name, f in fields.items()}
        if self.bulk is not None:  # the particles of the phases that carry bulk surfactant
            out["bulk_carrier"] = (out["kind"] == FLUID) & np.isin(out["phase"], self.bulk.model.carriers)
        return out | {"t": self.t, "step": self.steps}
