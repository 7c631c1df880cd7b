"""Two checks against exact solutions: Couette start-up and the Laplace pressure jump of a drop at rest.

Question: does the solver get the two basic physics right, viscous momentum transport and surface tension?
Look at: couette.png and couette.mp4, the simulated velocity profiles on top of the exact Fourier series as the
flow starts up; laplace.png, the pressure stepping up by alpha/R at the interface r = R; the errors of both in
validation.json.

    python demos/validation.py --arch cpu

1. Couette start-up (scene couette, Re = 1, box 2R x 4R, walls at z = +-2 starting impulsively at +-2): the simulated
   u_x(z) at a few times over the exact Fourier series (tisph.scenes.couette.startup_profile), and the
   relative L2 error of each profile.
2. Static drop (scene static_drop, R = 1, alpha = 1, La = 100, 2D): the pressure of every particle against its
   distance r from the drop centre, with the exact Young-Laplace jump alpha/R = 1 (2D) at r = R; the measured
   jump is the scene's laplace_dp (mean pressure inside r < R - 3h minus outside r > R + 3h).

Both are coarse (res 10) so the demo takes about a minute on two CPU cores. Writes to renders/validation/:
couette.png, couette.mp4 (the profile approaching the exact one over time), laplace.png and validation.json
(the errors). Built on the Simulation API (tisph.Simulation: step, snapshot, diagnostics).
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import _common  # noqa: E402
from tisph import Simulation  # noqa: E402
from tisph.app.progress import advance, time_bar  # noqa: E402
from tisph.model.params import InputError  # noqa: E402
from tisph.model.setup import FLUID  # noqa: E402
from tisph.scenes.couette import startup_profile  # noqa: E402

COUETTE_TIMES = (0.05, 0.2, 0.5, 2.0)  # the profiles drawn on couette.png (diffusion time H^2 / (pi^2 nu) = 1.6)
LAPLACE_T = 2.0  # the static drop has settled by then (La = 100)
MOVIE_PX = (800, 480)
COUETTE = {"Re": 1.0, "Lx": 2.0}  # Lx 2R: room for the kernel's periodic support down to res 5


class Stepper:
    """Steps a Simulation to given times, at most max_steps in all (for quick checks), with a progress bar."""

    def __init__(self, sim, t_end, label, args):
        self.sim, self.budget = sim, args.max_steps
        self.bar = None if args.quiet else time_bar(t_end, label)

    def to(self, t):
        while self.sim.t < t - 1e-12 and (self.budget is None or self.budget > 0):
            self.sim.step()
            if self.budget is not None:
                self.budget -= 1
            if self.bar and self.sim.solver.steps % 20 == 0:
                advance(self.bar, self.sim.t, f"step {self.sim.solver.steps}")
        return self.sim.snapshot()

    def close(self):
        if self.bar:
            advance(self.bar, self.sim.t, f"step {self.sim.solver.steps}")
            self.bar.close()


def couette_profile(snap):
    fluid = snap["kind"] == FLUID
    z, u = snap["x"][fluid, -1], snap["v"][fluid, 0]
    order = np.argsort(z)
    layers, index = np.unique(np.round(z[order], 9), return_inverse=True)
    return layers, np.bincount(index, u[order]) / np.bincount(index)  # u_x averaged over each particle layer


def couette(args, overrides, out) -> dict:
    sim = Simulation("couette", dim=2, res=args.res, arch=args.arch, **overrides)
    st = sim.prep.setup
    H, U, nu = st.box_hi[-1] - st.box_lo[-1], st.u_wall, st.phases[0].eta / st.phases[0].rho0
    frame_times = np.linspace(0.0, max(COUETTE_TIMES), args.frames)
    stepper = Stepper(sim, max(COUETTE_TIMES), "couette", args)
    profiles = {}
    for t in sorted(set(COUETTE_TIMES) | set(frame_times)):
        snap = stepper.to(t)
        profiles[t] = (snap["t"], *couette_profile(snap))
    stepper.close()
    z_fine = np.linspace(-H / 2, H / 2, 400)
    errors = {}
    fig, ax = plt.subplots(figsize=(7, 4.5), dpi=100)
    for k, t in enumerate(COUETTE_TIMES):
        t_sim, z, u = profiles[t]
        colour = f"C{k}"
        ax.plot(startup_profile(z_fine, t_sim, U, H, nu), z_fine, color=colour, lw=1.2)
        ax.plot(u, z, "o", color=colour, ms=3.5, label=f"t = {t_sim:.3g}")
        exact = startup_profile(z, t_sim, U, H, nu)
        errors[f"{t_sim:.4g}"] = float(np.sqrt(np.mean((u - exact) ** 2) / max(np.mean(exact**2), 1e-300)))
    ax.plot([], [], "k-", lw=1.2, label="exact (Fourier series)")
    ax.set_xlabel("u_x  [G R]")
    ax.set_ylabel("z  [R]")
    ax.set_title(f"Couette start-up, Re = {sim.prep.values['Re']:g}, res {args.res}: SPH (dots, layer means) vs exact",
                 fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper left")
    fig.tight_layout()
    fig.savefig(out / "couette.png")
    plt.close(fig)
    couette_movie([profiles[t] for t in frame_times], z_fine, (U, H, nu), out / "couette.mp4")
    return {"profile_l2_error": errors}


def couette_movie(profiles, z_fine, flow, path):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from tisph.output.movie import open_mp4

    U, H, nu = flow
    fig = Figure(figsize=(MOVIE_PX[0] / 100, MOVIE_PX[1] / 100), dpi=100)
    canvas = FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    exact_line, = ax.plot([], [], "k-", lw=1.2, label="exact")
    dots, = ax.plot([], [], "o", color="C3", ms=4, label="SPH (layer means)")
    ax.set_xlim(-1.1 * U, 1.1 * U)
    ax.set_ylim(-H / 2, H / 2)
    ax.set_xlabel("u_x  [G R]")
    ax.set_ylabel("z  [R]")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper left")
    with open_mp4(path) as writer:
        for t, z, u in profiles:
            exact_line.set_data(startup_profile(z_fine, t, U, H, nu), z_fine)
            dots.set_data(u, z)
            ax.set_title(f"Couette start-up, t = {t:.3f}")
            canvas.draw()
            writer.append_data(np.asarray(canvas.buffer_rgba())[..., :3].copy())


def laplace(args, overrides, out) -> dict:
    sim = Simulation("static_drop", dim=2, res=args.res, arch=args.arch, **overrides)
    stepper = Stepper(sim, LAPLACE_T, "static_drop", args)
    snap = stepper.to(LAPLACE_T)
    stepper.close()
    measured = sim.diagnostics()
    exact = sim.prep.setup.alpha / 1.0  # alpha / R in 2D (R = 1)
    fluid = snap["kind"] == FLUID
    r = np.linalg.norm(snap["x"][fluid], axis=1)
    p = snap["p"][fluid]
    band = sim.solver.numerics.support
    p_out = p[r > 1 + band].mean()
    fig, ax = plt.subplots(figsize=(7, 4.5), dpi=100)
    drop = snap["phase"][fluid] == 1
    ax.plot(r[~drop], p[~drop] - p_out, ".", ms=3.5, color="C0", label="bulk particles")
    ax.plot(r[drop], p[drop] - p_out, ".", ms=3.5, color="C3", label="drop particles")
    ax.plot([0, 1, 1, r.max()], [exact, exact, 0, 0], "k-", lw=1.5, label="exact jump α/R")
    ax.axvspan(1 - band, 1 + band, color="0.85", zorder=0, label="interface band (±3h), not averaged")
    ax.set_xlabel("distance from the drop centre r  [R]")
    ax.set_ylabel("p − p_outside  [α/R]")
    ax.set_title(f"static drop, La = {sim.prep.values['La']:g}, res {args.res}, t = {snap['t']:.3g}: "
                 f"Δp = {measured['laplace_dp']:.3f} (exact {exact:g})", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper right")
    fig.tight_layout()
    fig.savefig(out / "laplace.png")
    plt.close(fig)
    return {"t": snap["t"], "laplace_dp": measured["laplace_dp"], "laplace_dp_exact": exact,
            "laplace_rel_error": abs(measured["laplace_dp"] - exact) / exact,
            "max_spurious_speed": measured["max_speed"]}


def main(argv=None) -> int:
    p = _common.parser("validation", __doc__, res=10, frames=20, max_steps=None)
    args, user = _common.parse(p, argv)
    if user:
        print("error: --set is not used by this demo (it runs fixed reference cases)", file=sys.stderr)
        return _common.EXIT_INPUT
    if args.frames < 2 or args.res < 4:
        print("error: --frames needs at least 2 and --res at least 4", file=sys.stderr)
        return _common.EXIT_INPUT
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    try:
        result = {"couette": couette(args, COUETTE, out), "static_drop": laplace(args, {"La": 100.0}, out)}
    except InputError as err:
        print(f"error: {err}", file=sys.stderr)
        return _common.EXIT_INPUT
    (out / "validation.json").write_text(json.dumps(result, indent=2) + "\n")
    if not args.quiet:
        c, s = result["couette"]["profile_l2_error"], result["static_drop"]
        print("Couette relative L2 error: " + ", ".join(f"t = {t}: {e:.3g}" for t, e in c.items()))
        print(f"Laplace jump {s['laplace_dp']:.4f} vs exact {s['laplace_dp_exact']:g} "
              f"({100 * s['laplace_rel_error']:.1f} %)")
    return _common.finish(0, args, [out / n for n in ("couette.png", "couette.mp4", "laplace.png", "validation.json")])


if __name__ == "__main__":
    sys.exit(main())
