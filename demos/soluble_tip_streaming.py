"""Tip streaming with a soluble surfactant (beyond the paper): the Fig. 7 drop, its surfactant exchanging with
the suspending liquid.

Question: if the surfactant can leave the interface into the liquid and come back (Langmuir kinetics), does
it still pile up at the tips and switch off their surface tension? Look at: movie.mp4 (Bi = 0 left: no
exchange, the insoluble interface of Fig. 7; Bi = 10 right: fast exchange), the interface coloured by Gamma
and the liquid by its bulk concentration C: next to the crowded tips the liquid takes surfactant up (dark
blue), next to the stretched, depleted sides it gives it off (light); surfactant.png: the kernel-averaged tip
Gamma stays lower with exchange, and alpha_min does not reach 0.

    python demos/soluble_tip_streaming.py --arch cpu

Both runs are the preset fig7-soluble (Ca = 0.4, Re = 1, Gamma0 = 1, Pe_s = 100, beta = 1/3, soluble in the
bulk with Pe_b = 10, adsorption depth R, coverage Gamma0/Gamma_inf = 1/3, starting in equilibrium), shortened
like demos/tip_streaming.py (8R box, t = 5, res 8). Bi = k_d/G compares the desorption rate with the shear
rate: at Bi = 0 nothing is exchanged, at Bi = 10 the interface relaxes towards equilibrium with the liquid in
about 1/(k_a C_eq + k_d) = 0.067 time units, faster than shear sweeps it to the tips, which keeps Gamma
closer to Gamma0 (Eggleton & Stebe 1998 report the same remobilisation for adsorption-controlled exchange).
The full comparison (18R box, t = 12, Bi = 0, 0.1, 1, 10): python benchmarks/soluble_biot.py (docs/soluble.md).

Writes to renders/soluble_tip_streaming/: movie.mp4 (the two runs side by side), surfactant.png (tip Gamma,
alpha_min, D and the interface mean Gamma against t), and bi0/ and bi10/ with each run's frames,
diagnostics.csv, summary.json and final.png. Built on tisph.app.run.RunRequest / run.
"""
from __future__ import annotations

import sys
from pathlib import Path

import _common
from tisph.scenes.presets import PRESETS

PRESET = "fig7-soluble"
SHORTER = {"Lx": "8"}  # over the preset's values (the 18R box)
RUNS = (("bi0", {"Bi": "0"}), ("bi10", {"Bi": "10"}))
PLOT = {"gamma_max_smooth": "tip Γ (kernel-averaged)", "alpha_min": "α_min", "D": "deformation D",
        "gamma_mean": "mean Γ = Σm_s / ΣA"}


def main(argv=None) -> int:
    p = _common.parser("soluble_tip_streaming", __doc__, res=8, t_end=5.0, frames=30, max_steps=None)
    args, user = _common.parse(p, argv)
    out = Path(args.out)
    base = {**{k: str(v) for k, v in PRESETS[PRESET].overrides.items()}, **SHORTER}
    labels = [f"Bi = {extra['Bi']}" for _, extra in RUNS]
    code, dirs = _common.compare_runs(args, out, [(name, {**base, **extra, **user}, label)
                                                  for (name, extra), label in zip(RUNS, labels)])
    if code != 0:
        return code
    _common.plot_columns([(label, d / "diagnostics.csv") for label, d in zip(labels, dirs)],
                         out / "surfactant.png", PLOT, title=f"{PRESET} (shortened): insoluble-like Bi = 0 "
                                                                 "against fast exchange Bi = 10")
    return _common.finish(0, args, [out / "movie.mp4", out / "surfactant.png"])


if __name__ == "__main__":
    sys.exit(main())
