"""Drop breakup at high capillary number: stretching, end bulbs, necking and a thread that tears (2D).

Question: what happens above the critical capillary number, where surface tension can no longer hold the drop
against the shear? Look at: movie.mp4, the drop drawn into a thread with bulbous ends that necks behind the
bulbs; fragments.png, n_fragments(t) and the largest fragment's share of the drop volume as the thread tears
(in 2D at the particle scale, not by the capillary instability of 3D: see below).

    python demos/breakup.py --arch cpu

A clean drop (Re = 1, lambda = 1) at Ca = 0.8, well above the critical Ca, in a long box (16R x 4R, x
periodic) so the stretched drop does not meet its periodic image. It stretches into a thread with bulbous ends
(t ~ 6), the neck behind each bulb and the middle of the thread thin (t ~ 10), and near t ~ 13 the thread tears
into fragments: n_fragments(t) climbs and the largest fragment's share of the drop volume falls below a half.
(At t ~ 6.4 the two tips already shed a particle each: n_fragments = 3 while the largest keeps 99 %.)

Be honest about 2D: a 2D "thread" is a liquid sheet, which has no Rayleigh-Plateau instability, so the
capillary pinch-off of the paper's 3D Fig. 4 (Ca = 0.4, 18R box) does not happen here. The thread thins
until it is about one particle spacing thick and then tears at that scale: the breakup time and the fragment
count depend on the resolution (finer --res delays it) and are not converged physics. The stretching, the
end bulbs and the necking are physical. A single stray particle counts as a fragment (fragments are clusters
of drop particles closer than 1.5 dx). Coarse (res 8, t = 14) so it runs in about a minute and a half on
two CPU cores.

Writes to renders/breakup/: frames/*.png, movie.mp4, fragments.png (n_fragments(t), largest fragment's
volume fraction, D(t)), diagnostics.csv, config.json, summary.json, final.png. Built on tisph.app.run.RunRequest / run.
"""
from __future__ import annotations

import sys
from pathlib import Path

import _common

CASE = {"Ca": "0.8", "Re": "1", "viscosity_ratio": "1", "Lx": "16", "Lz": "4"}
PLOT = {"n_fragments": "n_fragments", "largest_fraction": "largest fragment\n(volume fraction)",
        "D": "deformation D"}


def main(argv=None) -> int:
    p = _common.parser("breakup", __doc__, res=8, t_end=14.0, frames=36, max_steps=None)
    args, user = _common.parse(p, argv)
    overrides = {**CASE, **user}
    out = Path(args.out)
    code, summary = _common.run_case(args, out, overrides)
    if code != 0:
        return code
    _common.plot_columns([("breakup", out / "diagnostics.csv")], out / "fragments.png", PLOT,
                         title=f"2D drop at Ca = {overrides['Ca']}, box {overrides['Lx']}R x {overrides['Lz']}R, "
                               f"res {args.res}")
    if not args.quiet and summary:
        print(f"final: {summary.get('n_fragments')} fragments, largest {summary.get('largest_fraction', 0):.2f} "
              "of the drop volume")
    return _common.finish(code, args, [out / "movie.mp4", out / "fragments.png"])


if __name__ == "__main__":
    sys.exit(main())
