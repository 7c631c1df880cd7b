"""The GPU campaign's pictures, drawn with matplotlib and tisph's own painter (no pyvista, which the device
machine lacks): throughput.png (rate and step cost against particles), cases.png (D(t), Gamma(t)) and
final_states.png (x-z slices of each case's last state)."""
from __future__ import annotations

import json
from pathlib import Path

from _common import load_run, plot_runs
from campaign.cost import ASSUMED_RATE


def chart_throughput(results: list, path: Path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ok = [r for r in results if r.get("status") == "ok"]
    if not ok:
        return
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4), dpi=100)
    for p, colour in (("f32", "tab:blue"), ("f64", "tab:orange")):
        mine = sorted((r for r in ok if r["precision"] == p), key=lambda r: r["n_fluid"])
        if mine:
            n = [r["n_fluid"] for r in mine]
            a1.plot(n, [r["particle_steps_per_s"] / 1e6 for r in mine], "o-", c=colour, label=p)
            a2.plot(n, [r["ratio_step_to_density_pass"] for r in mine], "o-", c=colour, label=p)
        if p in ASSUMED_RATE.get(ok[0]["arch"], {}):
            a1.axhline(ASSUMED_RATE[ok[0]["arch"]][p] / 1e6, ls="--", c=colour, lw=0.8, label=f"{p} target")
    for ax in (a1, a2):
        ax.set_xscale("log")
        ax.set_xlabel("fluid particles (3D half box, clean drop)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    a1.set_ylabel("million particle-steps / s")
    a2.set_ylabel("step cost in bare density passes")
    a2.axhline(3.0, ls="--", c="k", lw=0.8)
    fig.suptitle(f"Solver.step() throughput, {ok[0]['arch']} ({ok[0]['backend']})", fontsize=10)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def chart_cases(rows: list, path: Path):
    runs = [load_run(Path(r["dir"])) for r in rows if r.get("summary")]
    runs = [r for r in runs if "summary" in r and len(r["columns"]["t"]) > 1]
    if runs:
        t = min(r["columns"]["t"][-1] for r in runs if "fig2" in r["case"]) if any("fig2" in r["case"] for r in runs) \
            else runs[0]["columns"]["t"][-1]
        plot_runs(runs, (2 * t / 3, t), "3D half box: " + ", ".join(f"{r['case']} R/dx={r['res']}" for r in runs),
                  path)


def final_states(rows: list, path: Path):
    """x-z slices (|y| < dx, the half box mirrored) of each case's last good state, one above the other."""
    import numpy as np

    from tisph.io import checkpoint
    from tisph.output.render import FramePainter, frame_text, write_png
    from tisph.output.render3d import full_snapshot

    panels = []
    for r in rows:
        ck = Path(r["dir"]) / checkpoint.NAME
        if not ck.exists():
            continue
        _, good, _ = checkpoint.load(ck)
        snap = {k: (v.item() if isinstance(v, np.ndarray) and v.ndim == 0 else v) for k, v in good.items()}
        snap = full_snapshot(snap, True)
        config = json.loads((Path(r["dir"]) / "config.json").read_text())
        text = frame_text(snap, f"{r['case']} 3D R/dx={r['res']} ({r['status']})", config["parameters"])
        panels.append(FramePainter(snap, 1.0 / r["res"]).paint(snap, text, arrows=True))
    if panels:
        write_png(path, np.concatenate(panels, axis=0))


def draw(record: dict, out: Path):
    """The three pictures into `out`, a failing one a warning of the record (a picture must never cost it), and
    the record's list of the pictures there."""
    for name, fn in (("throughput.png", lambda p: chart_throughput(record["throughput"], p)),
                     ("cases.png", lambda p: chart_cases(record["cases"], p)),
                     ("final_states.png", lambda p: final_states([r for r in record["cases"] if r.get("dir")], p))):
        try:
            fn(out / name)
        except Exception as err:  # a picture must never cost the record
            record["warnings"].append(f"{name}: {type(err).__name__}: {err}")
    record["pictures"] = sorted(p.name for p in out.glob("*.png"))
