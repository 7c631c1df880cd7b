"""The same sheared drop clean and with insoluble surfactant (Adami, Hu & Adams, Figs. 2-3), side by side.

Question: what does surfactant change in a drop sheared at the same capillary number? Look at: movie.mp4 (clean
left, surfactant right, its interface coloured by Gamma): the surfactant collects at the tips; deformation.png:
D(t) of both (the laden drop stretches further while it deforms, t < 4) and their inclination.

    python demos/clean_vs_surfactant.py --arch cpu

Both runs are the paper's Fig. 2/3 drop (Re = 1, lambda = 1, box 8R x 4R) at Ca = 0.3, one with a clean
interface and one with the paper's Gamma0 = 1, Pe_s = 10, beta = 1/3, alpha_hat = 1.5 alpha0 (Ca is defined
with alpha(Gamma0), so both start with the same surface tension). Shear sweeps surfactant towards the tips
(Gamma_max ~ 2.3 against Gamma0 = 1, depleted along the sides), where the surface tension drops, and Marangoni
stresses oppose the interface's motion. What this coarse 2D run shows: while the drops stretch (t < 4) the
surfactant-laden one deforms slightly more, as in the paper; later it relaxes a little below the clean one
(D = 0.49 against 0.52 at t = 6), unlike the paper's 3D steady state (Fig. 3); that late difference has not
been checked against resolution. --set Pe_s=100 sharpens the tips' concentration. Coarse (res 8) and
shortened (t = 6 instead of 15) so it runs in well under two minutes on two CPU cores.

Writes to renders/clean_vs_surfactant/: movie.mp4 (the two runs side by side, clean left), deformation.png
(D(t) and the inclination of both, Gamma_max(t) of the surfactant run), and clean/ and surfactant/ with each
run's frames, diagnostics.csv, summary.json and final.png. Built on tisph.app.run.RunRequest / run.
"""
from __future__ import annotations

import sys
from pathlib import Path

import _common

CASE = {"Ca": "0.3", "Re": "1", "viscosity_ratio": "1"}
SURFACTANT = {"gamma0": "1", "Pe_s": "10", "beta": str(1 / 3), "alpha_hat_ratio": "1.5"}
RUNS = (("clean", {}), ("surfactant", SURFACTANT))
PLOT = {"D": "deformation D", "angle_deg": "inclination [deg]",
        "gamma_max_smooth": "Γ_max (surfactant, kernel-averaged)"}


def main(argv=None) -> int:
    p = _common.parser("clean_vs_surfactant", __doc__, res=8, t_end=6.0, frames=30, max_steps=None)
    args, user = _common.parse(p, argv)
    out = Path(args.out)
    laden = {**CASE, **SURFACTANT, **user}
    code, _ = _common.compare_runs(args, out, [(name, {**CASE, **extra, **user}, f"{name} drop")
                                               for name, extra in RUNS])
    if code != 0:
        return code
    _common.plot_columns([(name, out / name / "diagnostics.csv") for name, _ in RUNS], out / "deformation.png",
                         PLOT, title=f"clean vs surfactant (Ca = {laden['Ca']}, Pe_s = {laden['Pe_s']}, "
                                     f"β = {float(laden['beta']):.3g})")
    return _common.finish(0, args, [out / "movie.mp4", out / "deformation.png"])


if __name__ == "__main__":
    sys.exit(main())
