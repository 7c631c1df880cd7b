"""The drops of a 3D sweep at their end, one tile a case: what the regime map's markers stand for.

For every case of a sweep folder (its sweep.json, in the sweep's order) the last good state of the case's
checkpoint.npz (a finished run writes one at its end) is drawn as the drop surface c = 1/2 with every piece
that left it, by the 3D frame painter's surface view (tisph/output/render3d.py; a half box is mirrored first),
seen from the side (SIDE_VIEW), on one length scale, coloured by the interpolated Gamma on one range for all
tiles: 0 to the largest of the surfaces' GAMMA_PERCENTILE-th percentiles (as render.gamma_limits takes it of
the particles). Each tile is titled with the case's parameters, the regime the sweep recorded, the time of the
state, and its droplets. A JSON beside the PNG records the commit, the command, the sweep folder and, per case,
the state's time, regime, droplets and largest share.

    python benchmarks/map_shapes.py runs/fig8-3d-res6 --name fig8-3d-res6-shapes [--columns 2]

A case without a checkpoint (not run, or run without --checkpoint-seconds) is left out, and named.
"""
import argparse
import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from tisph.io import checkpoint  # noqa: E402
from tisph.io.results import run_config  # noqa: E402
from tisph.output import render, render3d  # noqa: E402
from tisph.studies.jobs import provenance  # noqa: E402

TILE_PX = (880, 240)  # a thread in the 18R x 4R x 4R box seen from the side
SIDE_VIEW = (0.12, -1.0, 0.2)  # from the drop towards the camera: along -y, a little from +x and above


def end_state(case_dir: Path) -> dict | None:
    """The case's last good snapshot (dict of arrays, with 't'), or None without a checkpoint."""
    path = case_dir / checkpoint.NAME
    if not path.is_file():
        return None
    return checkpoint.load(path)[1]


def title(row: dict, axes: list, t: float) -> str:
    params = ", ".join(f"{a} {row[a]:.3g}" for a in axes)
    return (f"{params}: {row['regime'].replace('_', ' ')}; t = {t:.0f}: {row.get('n_droplets', '?')} droplets, "
            f"largest {100 * row.get('largest_fraction', float('nan')):.0f} %")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("sweep", help="a sweep folder (sweep.json and cases/)")
    ap.add_argument("--name", required=True, help="file stem in --out")
    ap.add_argument("--columns", type=int, default=2)
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results"))
    args = ap.parse_args(argv)
    folder = Path(args.sweep)
    table = json.loads((folder / "sweep.json").read_text())
    axes, rows = table["axes"], table["rows"]
    states, missing = [], []
    for row in rows:
        snap = end_state(folder / row["dir"])
        (states if snap is not None else missing).append((row, snap))
    if not states:
        raise SystemExit(f"{folder}: no case has a checkpoint.npz")
    dx = float(run_config(folder / states[0][0]["dir"] / "diagnostics.csv")["derived"]["dx"])
    full = [render3d.full_snapshot(snap) for _, snap in states]
    surfaces = [render3d.drop_surface(s, dx, half_y=False) for s in full]
    tops = [np.percentile(s.point_data["gamma"], render.GAMMA_PERCENTILE) for s in surfaces
            if s is not None and "gamma" in s.point_data]
    gamma_range = (0.0, float(max(tops, default=1.0)))
    extent = np.max([render3d.view_extent(s.points, SIDE_VIEW) for s in surfaces if s is not None],
                    axis=0)  # one length scale for all tiles
    pl = render3d.plotter(TILE_PX)
    images = []
    for s, snap in zip(surfaces, full):
        centre = np.asarray(s.bounds).reshape(3, 2).mean(axis=1) if s is not None else render3d.drop_centre(snap)
        images.append(render3d.surface_image(s, gamma_range, centre, extent, pl, SIDE_VIEW))
    pl.close()

    import matplotlib.pyplot as plt
    from matplotlib import cm, colors

    n_rows = -(-len(states) // args.columns)
    fig, grid = plt.subplots(n_rows, args.columns, figsize=(5.6 * args.columns + 1.0, 1.75 * n_rows + 0.6),
                             squeeze=False)
    for ax in grid.ravel():
        ax.axis("off")
    cases = []
    for ax, image, (row, snap) in zip(grid.ravel(), images, states):
        t = float(snap["t"])
        ax.imshow(image)
        ax.set_title(title(row, axes, t), fontsize=8, pad=2)
        cases.append({"case": row["case"], **{a: row[a] for a in axes}, "t": t, "regime": row["regime"],
                      "n_droplets": row.get("n_droplets"), "largest_fraction": row.get("largest_fraction")})
    bar = fig.colorbar(cm.ScalarMappable(colors.Normalize(*gamma_range), render.GAMMA_CMAP), ax=grid.ravel().tolist(),
                       shrink=0.5, pad=0.02)
    bar.set_label("surfactant Γ / Γ0")
    fig.suptitle(f"{table.get('what', folder.name)}: the drops at the end of each case (one length scale)", fontsize=10)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    fig.savefig(out / f"{args.name}.png", dpi=110)
    record = {**provenance("python benchmarks/map_shapes.py"), "sweep": str(folder), "gamma_range": gamma_range,
              "cases": cases, "left_out": [row["case"] for row, _ in missing]}
    (out / f"{args.name}.json").write_text(json.dumps(record, indent=2) + "\n")
    print(f"wrote {out / args.name}.png, .json ({len(cases)} cases" +
          (f"; no checkpoint: {', '.join(record['left_out'])})" if missing else ")"))


if __name__ == "__main__":
    main()
