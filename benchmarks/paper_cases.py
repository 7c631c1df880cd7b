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
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from _common import ROOT, load_run, plot_runs, tabulate
from tisph.studies.jobs import provenance, tisph_process

DEFAULT_CASES = ("fig2-clean", "fig2-surfactant", "dilution", "fig7-tipstreaming")


def run_case(preset, dim, res, t_end, extra, work, threads) -> Path:
    out = Path(work) / preset
    args = ["run", "--preset", preset, "--dim", str(dim), "--res", str(res), "--out", str(out), "--no-render",
            "--quiet"] + (["--t-end", str(t_end)] if t_end else []) + extra
    proc = tisph_process(args, threads, cwd=ROOT)
    (out / "stderr.txt").parent.mkdir(parents=True, exist_ok=True)
    (out / "stderr.txt").write_text(proc.stderr[-400:] or f"exit {proc.returncode}")
    return out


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
            threads = max(1, (os.cpu_count() or 1) // args.jobs)  # the cores shared by the cases at once
            with ThreadPoolExecutor(args.jobs) as pool:
                dirs = list(pool.map(lambda c: run_case(c, args.dim, args.res, args.t_end, extra, work, threads),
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
    record = {**provenance("python benchmarks/paper_cases.py"), "rows": rows}
    stem.with_suffix(".json").write_text(json.dumps(record, indent=2) + "\n")
    title = (f"Paper cases, {dim}D, R/dx = {', '.join(f'{r:g}' for r in resolutions)}"
             + (f", means over t in [{window[0]:g}, {window[1]:g}]" if window else ""))
    table = markdown(rows, title)
    stem.with_suffix(".md").write_text(table)
    if done:
        plot_runs(runs, window, title, stem.with_suffix(".png"))
    print(table)


if __name__ == "__main__":
    main()
