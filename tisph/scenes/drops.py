"""Drops at rest and oscillating in a fully periodic box, and the drop diagnostics all drop scenes share.

Units: R = 1, rho_bulk = 1, alpha = 1; the Laplace number La = alpha rho R / eta^2 sets the viscosity.
Exact references (docs/equations.md, A): Laplace jump alpha/R (2D), 2 alpha/R (3D);
mode-n capillary oscillation: 2D omega^2 = n (n^2 - 1) alpha / ((rho_d + rho_b) R^3),
3D omega^2 = n (n - 1) (n + 1) (n + 2) alpha / (((n + 1) rho_d + n rho_b) R^3) (Lamb 1932, inviscid).
A drop in another viscous liquid oscillates markedly slower than that: the tangential velocity of the two
potential flows jumps at the interface, and the vorticity layer of thickness sqrt(2 nu / omega) that removes
the jump shifts the frequency by O(sqrt(nu / (omega R^2))) = O(La^-1/4) (-9.6 % in 2D at La = 1000, -5.4 % at
1e4, -3.0 % at 1e5). `capillary_mode_2d` solves the linear viscous normal-mode problem exactly (2D).
"""
import math

import numpy as np

from tisph.analysis import diagnostics, regime
from tisph.model.params import InputError, Param
from tisph.model.setup import DROP, FLUID, Phase, Setup
from tisph.scenes.base import Scene, check_resolution, fill_box, lattice_count, support_in_dx, with_numerics


def rest_params(La: float = 100.0, box: float = 4.0) -> tuple:
    """The parameters of a drop in a periodic box, with scene-specific defaults for La and box."""
    return (
        Param("La", La, "-", "Laplace number alpha rho R / eta^2 (sets the viscosity)", 1.0, 1e5),
        Param("box", box, "R", "side of the periodic box", 2.5, 40.0),
        Param("density_ratio", 1.0, "-", "rho_drop / rho_bulk", 0.001, 1000.0),
        Param("viscosity_ratio", 1.0, "-", "eta_drop / eta_bulk", 0.01, 100.0),
    )


def _bessel_i_scaled(n, z, nodes=400):
    """exp(-z) I_n(z), integer n, complex z: (1/pi) int_0^pi exp(z (cos t - 1)) cos(n t) dt. The integrand
    is smooth and periodic, so the trapezoid rule converges spectrally (exact to round-off for |z| < ~1e4)."""
    t = np.linspace(0.0, np.pi, nodes + 1)
    f = np.exp(z * (np.cos(t) - 1.0)) * np.cos(n * t)
    return (f.sum() - 0.5 * (f[0] + f[-1])) / nodes


def _bessel_k_scaled(n, z):
    """exp(z) K_n(z), Re z > 0: int_0^inf exp(-z (cosh t - 1)) cosh(n t) dt (trapezoid; the integrand is
    analytic and decays doubly exponentially, so the rule converges exponentially in 1/step)."""
    step = min(0.01, 0.1 / math.sqrt(abs(z)))
    t = np.arange(0.0, math.acosh(1.0 + 80.0 / z.real) + 1.0, step)
    f = np.exp(-z * (np.cosh(t) - 1.0)) * np.cosh(n * t)
    return step * (f.sum() - 0.5 * f[0])


def _mode_determinant(s, n, rho_d, rho_b, eta_d, eta_b):
    """Determinant of the linear normal-mode conditions at r = R = 1 (alpha = 1), growth rate s.

    Drop (1, r < R) and bulk (2): u = grad phi + curl(psi e_z), phi_1 = A r^n cos n theta,
    phi_2 = B r^-n cos n theta, psi_1 = C I_n(q_1 r) sin n theta, psi_2 = D K_n(q_2 r) sin n theta,
    q_k^2 = s rho_k / eta_k, p_k = -rho_k s phi_k, interface r = R + E cos n theta. Rows: u_r1 = s E,
    u_r2 = s E, u_theta continuous, shear stress continuous, normal stress jump = alpha (n^2 - 1) E / R^2.
    Bessel columns use exponentially scaled functions and every column is normalised (same roots)."""
    q1, q2 = np.sqrt(s * rho_d / eta_d + 0j), np.sqrt(s * rho_b / eta_b + 0j)
    i_n, k_n = _bessel_i_scaled(n, q1), _bessel_k_scaled(n, q2)
    di = 0.5 * (_bessel_i_scaled(n - 1, q1) + _bessel_i_scaled(n + 1, q1))  # I_n' = (I_n-1 + I_n+1) / 2
    dk = -0.5 * (_bessel_k_scaled(n - 1, q2) + _bessel_k_scaled(n + 1, q2))  # K_n' = -(K_n-1 + K_n+1) / 2
    m = np.array([
        [n, 0, n * i_n, 0, -s],
        [0, -n, 0, n * k_n, -s],
        [-n, n, -q1 * di, q2 * dk, 0],
        [-2 * eta_d * n * (n - 1), -2 * eta_b * n * (n + 1), eta_d * (2 * q1 * di - (q1**2 + 2 * n**2) * i_n),
         -eta_b * (2 * q2 * dk - (q2**2 + 2 * n**2) * k_n), 0],
        [rho_d * s + 2 * eta_d * n * (n - 1), -(rho_b * s + 2 * eta_b * n * (n + 1)), 2 * eta_d * n * (q1 * di - i_n),
         -2 * eta_b * n * (q2 * dk - k_n), n**2 - 1]], dtype=complex)
    return np.linalg.det(m / np.abs(m).max(axis=0))


def capillary_mode_2d(n, rho_d, rho_b, eta_d, eta_b) -> complex:
    """Complex growth rate s = -gamma + i omega of the least damped mode-n capillary oscillation of a 2D drop
    (R = 1, alpha = 1) in an unbounded viscous liquid, from the linearised Navier-Stokes equations in both
    phases. Secant iteration on the determinant, continued in the viscosity from nearly inviscid (where
    s = i omega_Lamb) to the actual values, so it stays on the capillary branch.
    Checks: eta -> 0 gives Lamb's omega; a free drop (rho_b, eta_b -> 0) decays at 2 n (n - 1) nu / R^2."""
    w0 = math.sqrt(n * (n * n - 1) / (rho_d + rho_b))
    s = complex(0.0, w0)
    for f in np.geomspace(min(1.0, 1e-5 / max(eta_d, eta_b)), 1.0, 24):
        args = (n, rho_d, rho_b, f * eta_d, f * eta_b)
        a, b = s, s * (1 + 1e-3) + 1e-4
        fa, fb = _mode_determinant(a, *args), _mode_determinant(b, *args)
        for _ in range(60):
            if fb == fa or abs(b - a) < 1e-13 * abs(b):
                break
            a, b, fa = b, b - fb * (b - a) / (fb - fa), fb
            fb = _mode_determinant(b, *args)
        s = b
    return complex(s)


def drop_columns(sim, snap: dict, previous: dict | None = None) -> dict:
    """Deformation (second moments, boundary cross-check), volume, fragments and droplet splits of phase 1
    (tisph/analysis/regime.py; ``previous``: the snapshot of the previous row, None at the first); with surfactant
    also `surfactant_shed`, the share of m_s that left with the smaller fragments (tip streaming)."""
    drop = (snap["kind"] == FLUID) & (snap["phase"] == DROP)
    period, dx = sim.grid.length[0], sim.setup.dx
    x, vol = snap["x"][drop], snap["vol"][drop]
    shape = diagnostics.deformation(x, vol, period_x=period)
    centre = np.array(shape["centroid"], dtype=float)
    half = sim.dim == 3 and sim.grid.mirror_axis == 1 and sim.grid.lo[1] == 0.0
    if half:
        centre[1] = 0.0  # the section through the symmetry plane
    rim = diagnostics.outer_rim(x, centre, n_sectors=max(8, int(2 * np.pi * shape["b"] / (3 * dx))),
                                period_x=period, band=dx)
    cross = diagnostics.interface_deformation(rim, centre, period_x=period, band=dx)
    link, mirror = 1.5 * dx, (1, 0.0) if half else None
    frag = diagnostics.fragments(x, vol, link=link, period_x=period, mirror=mirror)
    out = {"D": shape["D"], "angle_deg": shape["angle_deg"], "D_iface": cross["D_iface"],
           "drop_volume": float(vol.sum()) * (2 if half else 1),
           "elongation": diagnostics.signed_elongation(x, vol, period_x=period),
           "n_fragments": frag["n_fragments"], "largest_fraction": frag["largest_fraction"]}
    gamma = None
    if "surfactant_mass" in snap:
        carrier = (snap["kind"] == FLUID) & (snap["surfactant_mass"] != 0.0)
        mass = snap["surfactant_mass"][carrier]
        owner = diagnostics.carrier_labels(x, frag["labels"], frag["main"], snap["x"][carrier],
                                           sim.numerics.support, period_x=period)
        out["surfactant_shed"] = float(mass[owner != frag["main"]].sum() / mass.sum()) if mass.sum() else 0.0
        gamma = regime.enrichment(owner, mass, snap["area"][carrier], len(frag["label_volume"]))
    before = None
    if previous is not None:
        x_before = previous["x"][drop]
        before = diagnostics.fragments(x_before, previous["vol"][drop], link=link, period_x=period,
                                       mirror=mirror) | {"x": x_before}
    out.update(regime.split_columns(x, vol, frag, before, sim.dim, dx, period, gamma))
    return out


def laplace_jump(sim, snap: dict) -> float:
    """Mean pressure inside r < R - 3h minus outside r > R + 3h (away from the interface band)."""
    fluid = snap["kind"] == FLUID
    r = np.linalg.norm(snap["x"][fluid], axis=1)
    p = snap["p"][fluid]
    band = sim.numerics.support
    return float(p[r < 1.0 - band].mean() - p[r > 1.0 + band].mean())


class DropAtRest(Scene):
    """A drop (phase 1) of radius R at the centre of a fully periodic box."""

    reference_length = "R"
    default_res = 20

    def shape(self, x, values):
        return np.linalg.norm(x, axis=1) < 1.0

    def check(self, values, dim, res):
        """A periodic cube of side box, whole spacings and at least 3 supports, holding the drop (diameter 2)
        with two kernel supports to spare."""
        dx, half = 1.0 / res, values["box"] / 2
        check_resolution({"Lx": values["box"], "Ly": values["box"], "Lz": values["box"], **values},
                         -np.full(dim, half), np.full(dim, half), dx, periodic_axes=range(dim))
        if values["box"] <= 2.0 + 2 * support_in_dx(values) * dx:
            raise InputError(f"parameter 'box' = {values['box']:g} must exceed the drop diameter 2 plus two "
                             "kernel supports")

    def build(self, values, dim, res):
        self.check(values, dim, res)
        dx = 1.0 / res
        half = values["box"] / 2
        lo, hi = -np.full(dim, half), np.full(dim, half)
        x, kind = fill_box(lo, hi, dx, 0, walls=False)
        phase = self.shape(x, values).astype(int)
        eta_b = math.sqrt(1.0 / values["La"])  # alpha = rho = R = 1
        phases = (Phase(1.0, eta_b),
                  Phase(values["density_ratio"], eta_b * values["viscosity_ratio"], pressure=dim - 1.0))
        rho_min = min(1.0, values["density_ratio"])
        return Setup(dim=dim, dx=dx, h_factor=values["h_factor"], kernel=values["kernel"], box_lo=lo, box_hi=hi,
                     axes=("periodic",) * dim,
                     x=x, phase=phase, kind=kind, phases=phases, alpha=1.0,
                     velocity_scale=math.sqrt(1.0 / rho_min), length_scale=1.0, capillary_pressure=dim - 1.0)

    def estimate_particles(self, values, dim, res):
        half = values["box"] / 2
        return lattice_count(-np.full(dim, half), np.full(dim, half), 1.0 / res)  # no walls

    def interface_options(self, values):
        return True, False, False


class StaticDrop(DropAtRest):
    name = "static_drop"
    help = "drop at rest in a periodic box: Laplace pressure jump and spurious currents"
    default_t_end = 10.0  # the lattice start-up transient lasts t ~ 5-10 in 2D: the window [5, 10] is settled
    params = with_numerics(*rest_params())

    def columns(self, sim, values, snap, previous=None):
        return {"laplace_dp": laplace_jump(sim, snap), **drop_columns(sim, snap, previous)}

    def metrics(self, sim, values, history):
        """The Laplace jump as the mean over the second half of the run (the settled part at the default t_end),
        its relative error and that error's block standard error (8 blocks; None with fewer than 16 rows)."""
        t = np.array([h["t"] for h in history])
        late = t >= t[-1] / 2
        dp = np.array([h["laplace_dp"] for h in history])[late]
        exact = sim.dim - 1.0
        speed = np.array([h["max_speed"] for h in history])[late]
        return {"laplace_dp": float(dp.mean()), "laplace_dp_exact": exact,
                "laplace_rel_error": float(abs(dp.mean() - exact) / exact),
                "laplace_rel_error_se": diagnostics.block_standard_error(dp) / exact if len(dp) >= 16 else None,
                "laplace_dp_std": float(dp.std()), "laplace_dp_std_rel": float(dp.std() / exact),
                "laplace_dp_final": float(dp[-1]), "max_spurious_speed": float(speed.max()),
                "mean_spurious_speed": float(speed.mean()),
                "drop_volume_rel_drift": float(history[-1]["drop_volume"] / history[0]["drop_volume"] - 1)}


class OscillatingDrop(DropAtRest):
    name = "oscillating_drop"
    help = "mode-2 capillary oscillation of a drop from a small shape perturbation"
    default_t_end = 8.0
    params = with_numerics(
        *rest_params(La=1000.0, box=5.0),
        Param("amplitude", 0.05, "R", "initial mode-2 radius perturbation eps: r = R (1 + eps P_2)", 0.005, 0.3),
    )

    def shape(self, x, values):
        r = np.linalg.norm(x, axis=1)
        cos = np.divide(x[:, 0], r, out=np.ones_like(r), where=r > 0)
        mode = 2 * cos**2 - 1 if x.shape[1] == 2 else 1.5 * cos**2 - 0.5  # cos(2 theta) / P_2(cos theta)
        return r < 1.0 + values["amplitude"] * mode

    def frequency_exact(self, dim, values):
        rd, rb = values["density_ratio"], 1.0
        w2 = 6.0 / (rd + rb) if dim == 2 else 24.0 / (3 * rd + 2 * rb)
        return math.sqrt(w2)

    def viscous_mode(self, dim, values):
        """(omega, gamma) of the linear viscous theory in 2D (capillary_mode_2d); (nan, nan) in 3D."""
        if dim != 2:
            return math.nan, math.nan
        eta_b = math.sqrt(1.0 / values["La"])
        s = capillary_mode_2d(2, values["density_ratio"], 1.0, eta_b * values["viscosity_ratio"], eta_b)
        return s.imag, -s.real

    def columns(self, sim, values, snap, previous=None):
        return drop_columns(sim, snap, previous)

    def metrics(self, sim, values, history):
        """frequency_exact / frequency_rel_error: against Lamb's inviscid frequency (kept for comparison with
        earlier runs); frequency_viscous / frequency_viscous_rel_error: against the linear viscous theory of
        the same La (2D), the reference that the run should actually reproduce. decay_rate from the
        extrema of the elongation signal, decay_rate_viscous its theoretical value."""
        t = np.array([h["t"] for h in history])
        signal = np.array([h["elongation"] for h in history])
        omega = diagnostics.oscillation_frequency(t, signal)
        exact = self.frequency_exact(sim.dim, values)
        omega_v, gamma_v = self.viscous_mode(sim.dim, values)
        s = signal - signal.mean()
        ext = np.r_[0, np.nonzero((np.abs(s[1:-1]) >= np.abs(s[:-2])) & (np.abs(s[1:-1]) > np.abs(s[2:])))[0] + 1]
        return {"frequency": omega, "frequency_exact": exact, "frequency_rel_error": abs(omega - exact) / exact,
                "frequency_viscous": omega_v, "frequency_viscous_rel_error": abs(omega - omega_v) / omega_v,
                "decay_rate": diagnostics.decay_rate(t[ext], s[ext]), "decay_rate_viscous": gamma_v,
                "drop_volume_rel_drift": float(history[-1]["drop_volume"] / history[0]["drop_volume"] - 1)}
