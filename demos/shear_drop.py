"""A drop in simple shear flow (Adami, Hu & Adams, Figs. 1-3), in 2D by default: the first thing to run.

Question: how far does shear stretch a drop whose interface carries insoluble surfactant, and where does the
surfactant go? Look at: in movie.mp4 the interface particles coloured by Gamma, swept from the sides of the
drop to its tips; in diagnostics.png D(t) against the small-deformation theory line (2D: D = Ca) and the
kernel-averaged Gamma_max(t), the tip concentration, against 1/beta, where the surface tension vanishes.

    python demos/shear_drop.py --arch cpu

The default case is Ca = 0.3, Re = 1, Gamma0 = 1, Pe_s = 100, beta = 1/3, alpha_hat = 1.5 alpha0, R/dx = 10,
t = 4. What it shows: D rises past the first-order theory D = Ca (to about 0.52 by t = 3.5; in this box the
walls 2R away and Re = 1 alone make a clean drop deform ~1.9x the first-order value, docs/validation.md "The drop in
shear against theory"), and the tips' kernel-averaged Gamma climbs to 1/beta = 3 (it passes it near t = 3 and again at
t = 4), while the per-particle Gamma_max in diagnostics.csv jumps to ~11 on band-edge particles with a tiny area
(not what the tips carry, so diagnostics.png does not plot it). --preset fig2-clean or --set gamma0=0 gives the
clean drop. With --gui the same case runs in the live window (Ca, Re, Pe_s and beta on sliders; keys on the
window), as `python -m tisph run --gui` opens it.

Writes to renders/shear_drop/: frames/*.png, movie.mp4 (and movie.gif with --gif), diagnostics.csv and
diagnostics.png (D(t) with its theory line and the kernel-averaged Gamma_max(t) with the level 1/beta when the
scene reports them, else kinetic energy and maximum speed), config.json, summary.json and final.png. Built on
the public API: tisph.app.run.RunRequest and tisph.app.run.run.
"""
from __future__ import annotations

import sys
from pathlib import Path

import _common
from tisph.app.run import EXIT_OK, RunRequest, run
from tisph.output.plots import plot_diagnostics
from tisph.windows.session import interactive

# Small enough to finish in about a minute on two CPU cores, compilation included.
DEFAULTS = {"dim": 2, "res": 10, "t_end": 4.0, "frames": 40, "out": "renders/shear_drop"}
# The default case shows the paper's surfactant physics clearly: a strongly sheared drop (Ca = 0.3) with the
# paper's isotherm (Gamma0 = 1, beta = 1/3, alpha_hat = 1.5 alpha0) and little surface diffusion (Pe_s = 100),
# so surfactant is swept to the tips (kernel-averaged Gamma up to ~3 = 1/beta) where alpha drops. --preset or
# --set override it.
SURFACTANT_CASE = {"Ca": "0.3", "gamma0": "1", "Pe_s": "100", "beta": str(1 / 3), "alpha_hat_ratio": "1.5"}


def parse(argv=None) -> tuple:
    p = _common.parser("shear_drop", __doc__, helps={
        "t-end": f"end time in units of 1/G (default {DEFAULTS['t_end']:g}, or the preset's)"},
        dim=DEFAULTS["dim"], res=DEFAULTS["res"], t_end=None, frames=DEFAULTS["frames"], max_steps=None)
    p.add_argument("--preset", default=None,
                   help="one of the paper's shear_drop cases, e.g. fig2-clean (list: python -m tisph scenes); "
                        "--set values override it")
    p.add_argument("--vtk", action="store_true", help="also write vtk/*.vtp and particles.pvd for ParaView")
    p.add_argument("--gif", action="store_true", help="also write movie.gif")
    p.add_argument("--arrows", action="store_true", help="draw velocity arrows on the frames")
    p.add_argument("--no-render", action="store_true", help="no pictures or movie (diagnostics and JSON only)")
    p.add_argument("--live", default=None, metavar="FILE",
                   help="TOML file of live parameters (e.g. 'Ca = 0.4'), re-read every 10 steps: edit it while the "
                        "demo runs; changes are logged and shown on the frames")
    p.add_argument("--gui", action="store_true",
                   help="the live window with sliders for the live parameters, as `python -m tisph run --gui` "
                        "(needs a display; 3D also a Vulkan driver)")
    p.add_argument("--gui-frames", type=int, default=None, metavar="N",
                   help="with --gui: close the window after N frames, saving the last as OUT/window.png")
    return _common.parse(p, argv)


def main(argv=None) -> int:
    args, overrides = parse(argv)
    t_end = args.t_end if args.t_end is not None or args.preset else DEFAULTS["t_end"]
    if args.preset is None:
        overrides = {**SURFACTANT_CASE, **overrides}
    req = RunRequest(scene="shear_drop", preset=args.preset, dim=args.dim, res=args.res, t_end=t_end,
                     overrides=overrides, arch=args.arch, max_steps=args.max_steps, out=args.out,
                     render=not args.no_render, quiet=args.quiet, frames=args.frames, vtk=args.vtk, gif=args.gif,
                     arrows=args.arrows, live=args.live, gui=args.gui, gui_frames=args.gui_frames)
    code, summary = run(req, interactive if args.gui else None)
    out = Path(args.out)
    if summary is not None and not args.no_render:
        columns = plot_diagnostics(out / "diagnostics.csv", out / "diagnostics.png")
        if code == EXIT_OK and not args.quiet:
            print(f"diagnostics.png: {', '.join(columns)} over time; movie: {summary.get('movie', 'none')}")
    return code


if __name__ == "__main__":
    sys.exit(main())
