"""The paper's qualitative findings as one measured table (issue 4; paper Figs. 2, 3, 7 and the dilution remark).

Runs the presets fig2-clean, fig2-surfactant, dilution and fig7-tipstreaming (and optionally others) at one
dimension and resolution, one process each, or tabulates runs made before (--runs; a run whose parameters
differ from its preset's is labelled with them). Per case: D and inclination as time means over one window
common to all cases (default: the last third of the shortest run; the drop's D(t) overshoots and settles
slowly, so equal windows matter), with a block standard error and the spread; Gamma_max (particle and
kernel-averaged), alpha_min, the mean concentration sum m_s / sum A (dilution) and the tip concentration
(the kernel-averaged maximum), both as means over the window, fragments with the largest shares of
the drop volume and of the surfactant mass that left the main drop, surfactant-mass drift, wall time.
Writes benchmarks/results/paper_cases-<dim>d-res<res>.json, .md and .png (D(t) of every case, and the
surfactant's mean and kernel-averaged maximum concentration against t, the window shaded).

    python benchmarks/paper_cases.py --dim 2 --res 10 [--t-end T] [--cases fig2-clean,fig2-surfactant] [--jobs 2]
    python benchmarks/paper_cases.py --runs runs/a,runs/b [--window 20,30]   # tabulate existing run folders
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
DEFAULT_CASES = ("fig2-clean", "fig2-surfactant", "dilution", "fig7-tipstreaming")
BLOCKS = 5  # blocks for the standard error of the window means


def run_case(preset, dim, res, t_end, extra, work) -> Path:
    out = Path(work) / preset
    cmd = [sys.executable, "-m", "tisph", "run", "--preset", preset, "--dim", str(dim), "--res", str(res),
           "--out", str(out), "--no-render", "--quiet"] + (["--t-end", str(t_end)] if t_end else []) + extra
    proc = subprocess.run(cmd, cwd=ROOT, env=dict(os.environ, TI_SKIP_VERSION_CHECK="ON"), capture_output=True,
                          text=True)
    (out / "stderr.txt").parent.mkdir(parents=True, exist_ok=True)
    (out / "stderr.txt").write_text(proc.stderr[-400:] or f"exit {proc.returncode}")
    return out


def label(config: dict) -> str:
    """The preset's name, followed by the parameters in which the run differs from that preset."""
    from tisph.scenes import SCENES
    from tisph.scenes.presets import PRESETS

    name = config.get("preset")
    if name not in PRESETS:
        return config["scene"]
    base = SCENES[config["scene"]].resolve({k: str(v) for k, v in PRESETS[name].overrides.items()})
    changed = [f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}" for k, v in config["parameters"].items()
               if base.get(k) != v]
    return " ".join([name, *changed])


def load_run(out: Path) -> dict:
    """A run folder's config, summary and diagnostics columns (None where the run wrote no summary)."""
    if not (out / "summary.json").exists():
        err = (out / "stderr.txt").read_text() if (out / "stderr.txt").exists() else "no summary.json"
        return {"case": out.name, "status": "no summary", "stderr": err}
    from tisph.io.results import read_diagnostics

    config = json.loads((out / "config.json").read_text())
    columns = read_diagnostics(out / "diagnostics.csv")
    return {"case": label(config), "dim": config["dim"], "res": config["res"],
            "alpha0": config["derived"]["alpha"], "summary": json.loads((out / "summary.json").read_text()),
            "columns": columns, "dir": str(out)}


def block_error(values, blocks=BLOCKS) -> float:
    """Standard error of a time mean (tisph.analysis.diagnostics.block_standard_error over BLOCKS blocks)."""
    from tisph.analysis.diagnostics import block_standard_error

    return block_standard_error(values, blocks)


def tabulate(run: dict, window) -> dict:
    if "summary" not in run:
        return {k: run[k] for k in ("case", "status", "stderr")}
    summary, col = run["summary"], run["columns"]
    t = col["t"]
    inside = (t >= window[0] - 1e-9) & (t <= window[1] + 1e-9)
    if inside.sum() < 2 * BLOCKS:
        raise SystemExit(f"window [{window[0]:g}, {window[1]:g}]: run {run['dir']} has {inside.sum()} rows in it "
                         f"(t ends at {t[-1]:g}); choose a window that every run covers")
    row = {"case": run["case"], "dir": run["dir"], "status": summary["status"], "failure": summary.get("failure"),
           "t_end": float(t[-1]), "window": list(window), "wall_s": summary["wall_s"], "n_fluid": summary["n_fluid"],
           "steps": summary["steps"], "particle_steps_per_s": summary["particle_steps_per_s"]}
    for name in ("D", "angle_deg"):
        values = col[name][inside]
        row[f"{name}_mean"], row[f"{name}_spread"] = float(values.mean()), float(values.max() - values.min())
        row[f"{name}_sem"] = block_error(values)
    row["n_fragments_max"] = int(col["n_fragments"].max())
    row["volume_shed_max"] = float(1.0 - col["largest_fraction"].min())
    if "surfactant_shed" in col:  # tip streaming: the share of m_s that left with the small fragments
        row["surfactant_shed_max"] = float(col["surfactant_shed"].max())
    if "gamma_max" in col:
        row["gamma_max_peak"] = float(col["gamma_max"].max())
        row["gamma_max_final"] = float(col["gamma_max"][-1])
        if "gamma_max_smooth" in col:  # the tip concentration: its peak, and its mean in the window
            row["gamma_max_smooth_peak"] = float(col["gamma_max_smooth"].max())
            row["gamma_tip"] = float(col["gamma_max_smooth"][inside].mean())
        row["alpha_min_low"] = float(col["alpha_min"].min() / run["alpha0"])  # in units of alpha(Gamma0)
        if "gamma_mean" in col:  # surface dilution: sum m_s / sum A in the window, and the area stretch
            row["gamma_mean"] = float(col["gamma_mean"][inside].mean())
            row["area_stretch"] = float(col["interface_area"][inside].mean() / col["interface_area"][0])
        mass = col["surfactant_mass"]
        row["surfactant_mass_rel_drift"] = float(np.max(np.abs(mass / mass[0] - 1.0)))
    return row


def markdown(rows, title) -> str:
    head = ["case", "D (mean ± s.e.; spread/2)", "angle ° (± s.e.)", "Γ_max peak (particle / kernel-avg.)",
            "α_min / α0", "mean Γ / Γ0", "tip Γ / Γ0", "fragments (volume / m_s shed)", "Σm_s drift", "wall s"]
    lines = [title, "", "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        if r["status"] != "ok":
            lines.append(f"| {r['case']} | {r['status']}: {r.get('failure') or r.get('stderr', '')} |")
            continue
        g = lambda k, f="{:.3g}": f.format(r[k]) if k in r else "–"  # noqa: E731
        lines.append(f"| {r['case']} | {r['D_mean']:.3f} ± {r['D_sem']:.3f}; {r['D_spread'] / 2:.3f} | "
                     f"{r['angle_deg_mean']:.1f} ± {r['angle_deg_sem']:.1f} | "
                     f"{g('gamma_max_peak')} / {g('gamma_max_smooth_peak')} | {g('alpha_min_low')} | "
                     f"{g('gamma_mean')} | {g('gamma_tip')} | "
                     f"{r['n_fragments_max']} ({r['volume_shed_max']:.3f} / {g('surfactant_shed_max')}) | "
                     f"{g('surfactant_mass_rel_drift', '{:.1e}')} | {r['wall_s']:.0f} |")
    return "\n".join(lines) + "\n"


def plot(runs, window, title, path: Path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax_d, ax_g) = plt.subplots(1, 2, figsize=(11, 4.2), dpi=110)
    for run in (r for r in runs if "summary" in r):
        col = run["columns"]
        line, = ax_d.plot(col["t"], col["D"], lw=1.2, label=run["case"])
        for name, style in (("gamma_mean", "-"), ("gamma_max_smooth", ":")):
            if name in col:
                ax_g.plot(col["t"], col[name], style, color=line.get_color(), lw=1.2,
                          label=f"{run['case']}: {'mean' if name == 'gamma_mean' else 'max (kernel avg.)'}")
    for ax in (ax_d, ax_g):
        ax.axvspan(*window, color="0.9", zorder=0)
        ax.set_xlabel("t G")
        ax.grid(alpha=0.3)
    ax_d.set_ylabel("D = (L - B)/(L + B)")
    ax_g.set_ylabel("Γ / Γ0")
    ax_d.legend(fontsize=8)
    if ax_g.lines:
        ax_g.legend(fontsize=7)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def parse_window(text):
    if text is None:
        return None
    a, b = (float(v) for v in text.split(","))
    if not 0 <= a < b:
        raise SystemExit(f"--window {text}: allowed A,B with 0 <= A < B")
    return a, b


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--dim", type=int, default=2)
    ap.add_argument("--res", type=int, default=10)
    ap.add_argument("--t-end", type=float, default=None, help="override the presets' end times")
    ap.add_argument("--cases", default=",".join(DEFAULT_CASES))
    ap.add_argument("--set", action="append", default=[], help="extra KEY=VALUE for every case (e.g. half_y=true)")
    ap.add_argument("--jobs", type=int, default=1, help="cases run in parallel")
    ap.add_argument("--runs", default=None, help="comma-separated run folders to tabulate instead of running")
    ap.add_argument("--window", default=None, help="A,B: time window of the means (default: last third of the "
                                                     "shortest run)")
    ap.add_argument("--name", default=None, help="file stem (default paper_cases-<dim>d-res<res>)")
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results"))
    args = ap.parse_args()
    window = parse_window(args.window)
    extra = sum((["--set", s] for s in args.set), [])
    with tempfile.TemporaryDirectory() as work:
        if args.runs:
            runs = [load_run(Path(d)) for d in args.runs.split(",")]
        else:
            with ThreadPoolExecutor(args.jobs) as pool:
                dirs = list(pool.map(lambda c: run_case(c, args.dim, args.res, args.t_end, extra, work),
                                     args.cases.split(",")))
            runs = [load_run(d) for d in dirs]
        done = [r for r in runs if "summary" in r]
        resolutions = sorted({r["res"] for r in runs}, key=float)
        if len(resolutions) > 1:  # a resolution series: the resolution belongs in each label
            for r in runs:
                r["case"] += f" R/dx={r['res']:g}"
        if window is None and done:
            t_min = min(r["columns"]["t"][-1] for r in done)
            window = (2 * t_min / 3, t_min)
        rows = [tabulate(r, window) for r in runs]
    dim, res = (done[0]["dim"], done[0]["res"]) if done else (args.dim, args.res)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    stem = out / (args.name or f"paper_cases-{dim}d-res{res}")
    from tisph.studies.jobs import provenance

    record = {**provenance("python benchmarks/paper_cases.py"), "rows": rows}
    stem.with_suffix(".json").write_text(json.dumps(record, indent=2) + "\n")
    title = (f"Paper cases, {dim}D, R/dx = {', '.join(f'{r:g}' for r in resolutions)}"
             + (f", means over t in [{window[0]:g}, {window[1]:g}]" if window else ""))
    table = markdown(rows, title)
    stem.with_suffix(".md").write_text(table)
    if done:
        plot(runs, window, title, stem.with_suffix(".png"))
    print(table)


if __name__ == "__main__":
    main()
