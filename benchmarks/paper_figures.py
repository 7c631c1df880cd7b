"""Pictures like the paper's Figs. 4-6 from a run folder's VTK frames (run with --vtk): the drop surface
coloured by Gamma on one range for all the pictures (robust limits: 0 to the largest 98th percentile of the
interface values, render.gamma_limits, so band-edge spikes do not squeeze the surface into one colour), the
drop's particles cut open at the centre plane, and the x-z slice through the drop centre with velocity arrows
(Fig. 6), at the chosen times, for one run or several (stacked in one picture).

For each time the nearest VTK frame is drawn by the 3D frame painter (tisph/output/render3d.py; one painter for the
whole series, so the views share their scale) and the frames are stacked into one PNG; a JSON next to it
records the commit, the command, the run folder and, per picture, the frame's time and the diagnostics row
nearest to it (D, fragments, gamma_max_smooth).

    python benchmarks/paper_figures.py runs/fig5-3d-res6 --times 10,30,50 [--name fig5-3d-res6]
    python benchmarks/paper_figures.py runs/fig4-3d-res6 runs/fig5-3d-res6-t35 --times 35 --name fig6-3d-res6
"""
import argparse
import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from tisph.io.results import read_diagnostics  # noqa: E402
from tisph.io.vtk import RENAMED, read_pvd  # noqa: E402
from tisph.output import render, render3d  # noqa: E402
from tisph.studies.jobs import provenance  # noqa: E402

FROM_VTK = {v: k for k, v in RENAMED.items()}


def snapshot(path: Path) -> dict:
    """A VTK frame of tisph back as a snapshot dict (the names render3d reads)."""
    import pyvista as pv

    mesh = pv.read(path)
    snap = {FROM_VTK.get(k, k): np.asarray(mesh.point_data[k]) for k in mesh.point_data.keys()}
    snap["x"] = np.asarray(mesh.points)
    snap["t"] = float(mesh.field_data["time"][0])
    return snap


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("runs", nargs="+", metavar="run", help="3D run folders written with --vtk (several: stacked "
                   "in one picture, on one scale and one Gamma range, like Fig. 6)")
    p.add_argument("--times", required=True, help="comma-separated times, e.g. 10,30,50")
    p.add_argument("--name", default=None, help="output name (default: the run folder's name; needed for several)")
    args = p.parse_args(argv)
    runs = [Path(r) for r in args.runs]
    if args.name is None and len(runs) > 1:
        p.error("--name is needed with more than one run folder")
    wanted = [float(t) for t in args.times.split(",")]
    configs = {run: json.loads((run / "config.json").read_text()) for run in runs}
    first = configs[runs[0]]
    dx, half_y = first["derived"]["dx"], first["parameters"].get("half_y")  # one painter draws every run
    for run, config in configs.items():  # checked before any frame is read
        if config["dim"] != 3:
            p.error(f"{run} is a {config['dim']}D run: these pictures are 3D")
        if (config["derived"]["dx"], config["parameters"].get("half_y")) != (dx, half_y):
            p.error(f"{run}: another dx or half_y than {runs[0]}; one picture needs runs of one geometry")
    series = []  # (run, config, diagnostics, frame time, frame path, snapshot) for every run and time
    for run, config in configs.items():
        frames = read_pvd(run / "particles.pvd")
        rows = read_diagnostics(run / "diagnostics.csv")
        for t in wanted:
            frame_t, path = min(frames, key=lambda f: abs(f[0] - t))
            series.append((run, config, rows, frame_t, path, snapshot(path)))
    snaps = [s[-1] for s in series]
    painter = render3d.Frame3DPainter(snaps[0], dx, half_y=half_y)
    tops = [render.gamma_limits(s)[1] for s in snaps if "gamma" in s]
    gamma_range = (0.0, max(tops)) if tops else None  # one colour range: 0 to the largest of the robust tops
    ranges = [gamma_range if "gamma" in s else None for s in snaps]
    for s, g in zip(snaps, ranges):  # the views only grow: size them for the whole series first
        painter.paint(s, "", g)
    pictures, records = [], []
    for (run, config, rows, t, path, s), g in zip(series, ranges):
        k = int(np.argmin(np.abs(np.asarray(rows["t"]) - t)))
        row = {key: float(rows[key][k]) for key in ("t", "D", "n_fragments", "gamma_max_smooth") if key in rows}
        text = render.frame_text(s, f"{config.get('preset') or config['scene']} 3D R/Δx = {config['res']}",
                                 config["parameters"], row.get("D"))
        pictures.append(painter.paint(s, text, g))
        records.append({"run": str(run), "frame": str(path.relative_to(run)), "frame_t": t, "diagnostics_row": row})
    painter.close()
    name = args.name or runs[0].name
    out = ROOT / "benchmarks" / "results"
    import imageio.v2 as imageio

    imageio.imwrite(out / f"{name}.png", np.concatenate(pictures, axis=0))
    commands = {str(run): [config.get("command"), *config.get("resumed", [])] for run, config in configs.items()}
    (out / f"{name}.json").write_text(json.dumps({**provenance("python benchmarks/paper_figures.py"),
                                                  "run_commands": commands, "pictures": records}, indent=1) + "\n")
    print(f"wrote {out / name}.png and .json: " + ", ".join(f"{r['run']} t = {r['frame_t']:g}" for r in records))
    return 0


if __name__ == "__main__":
    sys.exit(main())
