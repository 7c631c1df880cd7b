"""Tip streaming (Adami, Hu & Adams, Fig. 7): a drop with little surface diffusion (Pe_s = 100, beta = 1/3).

Question: what happens at the tips when surface diffusion cannot spread the surfactant back, so the tips lose
their surface tension? Look at: movie.mp4, Gamma piling up at the tips, which are drawn out into points;
surfactant.png, the kernel-averaged tip concentration Gamma_max(t) (gamma_max_smooth: without the per-particle
spikes of the band edge) passing 1/beta = 3, and alpha_min(t) falling to 0.

    python demos/tip_streaming.py --arch cpu

The preset fig7-tipstreaming (Ca = 0.4, Re = 1, Gamma0 = 1, Pe_s = 100, beta = 1/3, alpha_hat = 1.5 alpha0)
in a shortened, coarse form: the 8R box instead of 18R, t = 5 instead of 12, res 8, so it runs in well under
a minute on two CPU cores. Shear convects surfactant to the drop tips much faster than surface diffusion spreads it
back, so Gamma piles up there: Gamma_max passes 1/beta = 3 within t ~ 1, where the linear isotherm
alpha = alpha_hat (1 - beta Gamma) reaches zero (alpha_min(t) falls from alpha(Gamma0) = 1/(Re Ca) to 0, the
solver clips alpha at 0), and the tips are drawn out into points - the condition for tip streaming. What follows
is at the particle scale here: the tip particle collects surfactant and hands it on as the interface particles
change, so Gamma_max(t) is a sawtooth, and no thin stream is shed (the thread of Fig. 7 is far thinner than
dx; surfactant mass stays conserved, surfactant_stranded stays 0). Pushed further the particle-scale pile-up
breaks the run: at --res 10 it stops near t = 5 with a negative Gamma (exit 3). --set Lx=18 --t-end 12 would
be Fig. 7's box and time (not tried here).

Writes to renders/tip_streaming/: frames/*.png and movie.mp4 (interface particles coloured by Gamma),
surfactant.png (Gamma_max(t), alpha_min(t), D(t)), diagnostics.csv, config.json, summary.json, final.png.
Built on tisph.app.run.RunRequest / run.
"""
from __future__ import annotations

import sys
from pathlib import Path

import _common
from tisph.scenes.presets import PRESETS

PRESET = "fig7-tipstreaming"
SHORTER = {"Lx": "8"}  # over the preset's values (the 18R box)
PLOT = {"gamma_max_smooth": "Γ_max (kernel-averaged)", "alpha_min": "α_min  (α(Γ0) = 1/(Re Ca))", "D": "deformation D"}


def main(argv=None) -> int:
    p = _common.parser("tip_streaming", __doc__, res=8, t_end=5.0, frames=30, max_steps=None)
    args, user = _common.parse(p, argv)
    overrides = {**{k: str(v) for k, v in PRESETS[PRESET].overrides.items()}, **SHORTER, **user}
    out = Path(args.out)
    code, summary = _common.run_case(args, out, overrides)
    if code != 0:
        return code
    _common.plot_columns([("tip streaming", out / "diagnostics.csv")], out / "surfactant.png", PLOT,
                         title=f"{PRESET} (shortened): Pe_s = {overrides['Pe_s']}, β = 1/3")
    return _common.finish(code, args, [out / "movie.mp4", out / "surfactant.png"])


if __name__ == "__main__":
    sys.exit(main())
