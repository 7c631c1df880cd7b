"""The clean drop in shear against small-deformation theory: confinement, inertia and resolution separated.

Every run is `python -m tisph run shear_drop --set initial_flow=linear ...` (the undisturbed shear from t = 0,
so no wall start-up transient), Ca, Re and the wall distance Lz varied, lambda = 1, one thread per run,
`--jobs` runs at a time. Runs go to --work (default runs/shear_theory) and are kept: a finished run is not
run again, so the sweep can be stopped and restarted; --analyse-only tabulates what is there.

Steady D: the mean over the window (the last 40 % of the run), with a block standard error, and the
drift = (mean of the window's second half) - (mean of its first half); a row is "steady" when the two halves
agree within 2 % of D.

Theory (tisph/analysis/theory.py; docs/equations.md, P13 and SH):
  3D unbounded, first order (Taylor 1934): D_T = Ca (19 lambda + 16) / (16 lambda + 16);
  3D between two walls, drop midway, first wall reflection (Shapira & Haber 1990): D = D_T [1 + C_s K (R/H)^3],
  K = (1 + 2.5 lambda)/(1 + lambda), C_s = 5.6996, H the wall gap Lz (tisph.analysis.theory.wall_strain_coefficient
  recomputes C_s from the reflection and shows it belongs to the full gap);
  2D unbounded, first order: D = Ca for every lambda.
Fits: at each (Re, Ca) the 2D confinement law D(Lz) = D_inf [1 + c (R/Lz)^2] through the wall distances
(least squares), and at each (Lz, Ca) the inertia D(Re) = D_0 + k Re (first order
in Re) through Re = 1 and 0.1; in 3D the resolution series D(dx) = D_res0 + a dx^q (Richardson).

    python benchmarks/shear_theory.py [--jobs 2] [--only 2d|3d] [--analyse-only] [--rerun-unfinished] [--reverse]

Writes benchmarks/results/shear_theory.json (with the commit), .md and .png.
"""
import argparse
import json
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import BLOCKS, figure, finish  # noqa: E402
from tisph.analysis.diagnostics import block_standard_error  # noqa: E402
from tisph.analysis.theory import confined_deformation, taylor_deformation  # noqa: E402
from tisph.studies.jobs import last_line, provenance, tisph_process  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent


def cases():
    """(name, dim, res, t_end, overrides) of the sweep, in the order they run. 3D (half box, Lx = 8, Ly = 4):
    Ca = 0.2, Re = 0.1, Lz = 8, R/dx 6, t = 10 (from the linear start D overshoots to 0.30 at t ~ 3 while the
    drop turns from 45 deg towards the flow, and settles after that; a 3D run at Re = 0.1 costs ~1 h per 4 time
    units on one core here, dt ~ dx^2 from the viscous limit, so Lz = 4 and other resolutions were not run).
    It is compared with the Re = 1 runs of the same box: benchmarks/results/paper_cases-3d-walls.json
    (R/dx 6, Lz = 4 and 8) and paper_cases-3d-convergence.json (Lz = 4, R/dx 6, 8, 10), whose observed order
    (0.94) extrapolates in resolution. 2D (Lx = 8, so the periodic images are 8R apart,
    R/dx = 10): Ca = 0.1 at Lz = 4, 8, 16 for Re = 0.1 (t = 6) and Re = 1 (t = 30). Ca = 0.2 at Lz = 4,
    Re = 1 (linearity in Ca) and the 2D resolution check are the preset series of
    benchmarks/results/paper_cases-2d-clean.json (R/dx 10, 15, 20)."""
    out = [("3d-Re0.1-Ca0.2-Lz8-res6", 3, 6, 10.0, {"Re": 0.1, "Ca": 0.2, "Lz": 8.0, "half_y": "true"})]
    grid = [(0.1, 0.1, lz) for lz in (4.0, 8.0, 16.0)] + [(1.0, 0.1, lz) for lz in (16.0, 4.0, 8.0)]
    for re_, ca, lz in grid:
        t_end = 30.0 if re_ == 1.0 else 6.0  # Re = 1 carries a slow wobble in 2D (period ~8): a long window
        out.append((f"2d-Re{re_:g}-Ca{ca:g}-Lz{lz:g}-res10", 2, 10, t_end, {"Re": re_, "Ca": ca, "Lz": lz}))
    return out


def run_case(case, work: Path, rerun_unfinished=False):
    name, dim, res, t_end, overrides = case
    out = work / name
    summary = out / "summary.json"
    done = json.loads(summary.read_text()) if summary.exists() else {}
    if done.get("status") == "ok" and done["t"] >= t_end - 1e-9:
        return out  # finished (a run stopped by SIGTERM is 'interrupted' and resumes from its checkpoint)
    if (out / "config.json").exists() and not done and not rerun_unfinished:
        print(f"{name}: started before and not finished (running elsewhere?): skipped", flush=True)
        return out
    if subprocess.run(["pgrep", "-f", f"{out}( |$)"], capture_output=True).returncode == 0:
        print(f"{name}: a process is running it (another sweep): skipped", flush=True)
        return out
    keep = ["--checkpoint-seconds", "300", "--quiet"]  # a checkpoint at the end too: the run can be extended
    if done.get("status") in ("ok", "interrupted") and (out / "checkpoint.npz").exists():  # go on to t_end
        cmd = ["run", "--resume", str(out), "--t-end", str(t_end), *keep]
    else:
        cmd = ["run", "shear_drop", "--dim", str(dim), "--res", str(res), "--t-end", str(t_end), "--out", str(out),
               "--no-render", *keep, "--set", "initial_flow=linear", "--set", "viscosity_ratio=1"]
        cmd += sum((["--set", f"{k}={v}"] for k, v in overrides.items()), [])
    proc = tisph_process(cmd, 1, cwd=ROOT)
    print(f"{name}: exit {proc.returncode} {last_line(proc) if proc.returncode else ''}", flush=True)
    return out


def steady(out: Path, window=None):
    """The window mean of D, its block standard error and the drift across the window."""
    from tisph.io.results import read_diagnostics

    summary = json.loads((out / "summary.json").read_text())
    config = json.loads((out / "config.json").read_text())
    col = read_diagnostics(out / "diagnostics.csv")
    t, d = col["t"], col["D"]
    a, b = window or (0.6 * t[-1], t[-1])
    inside = (t >= a - 1e-9) & (t <= b + 1e-9)
    values = d[inside]
    half = len(values) // 2
    mean, sem = float(values.mean()), block_standard_error(values, BLOCKS)
    drift = float(values[half:].mean() - values[:half].mean())
    p = config["parameters"]
    return {"name": out.name, "dim": config["dim"], "res": config["res"], "Re": p["Re"], "Ca": p["Ca"],
            "Lz": p["Lz"], "Lx": p["Lx"], "window": [a, b], "D": mean, "D_sem": sem, "D_drift": drift,
            "steady": abs(drift) <= 0.02 * mean, "angle_deg": float(col["angle_deg"][inside].mean()),
            "n_fluid": summary["n_fluid"], "wall_s": summary["wall_s"], "status": summary["status"],
            "t": t.tolist(), "D_t": d.tolist()}


def confinement_fit(lz, d):
    """D(Lz) = D_inf [1 + c (R/Lz)^2] by least squares (linear in 1/Lz^2): in 2D the walls' first reflection of
    the drop's far field decays as (R/H)^2. Also the largest residual."""
    x, y = 1.0 / np.asarray(lz, float) ** 2, np.asarray(d, float)
    slope, d_inf = np.polyfit(x, y, 1)
    return {"D_inf": float(d_inf), "c": float(slope / d_inf), "p": 2.0,
            "max_residual": float(np.max(np.abs(y - (d_inf + slope * x))))}


def richardson(dx, d):
    """D(dx) = D0 + a dx^q through three resolutions (q from the ratios), or q = 1 through two."""
    from scipy.optimize import brentq

    dx, d = np.asarray(dx, float), np.asarray(d, float)
    if len(dx) >= 3:
        h1, h2, h3 = dx[:3]
        r = (d[0] - d[1]) / (d[1] - d[2])
        q = brentq(lambda q: (h1**q - h2**q) / (h2**q - h3**q) - r, 0.05, 8.0) if r > 0 else float("nan")
    else:
        q = 1.0
    if not np.isfinite(q):
        return {"D0": float("nan"), "order": q}
    a = (d[0] - d[-1]) / (dx[0] ** q - dx[-1] ** q)
    return {"D0": float(d[-1] - a * dx[-1] ** q), "order": float(q)}


def analyse(rows):
    """The theory table: each row with its reference, plus the fits."""
    by = {(r["dim"], r["Re"], r["Ca"], r["Lz"], r["res"]): r for r in rows}
    fits = {"confinement_2d": [], "inertia_2d": []}
    for re_ in (1.0, 0.1):
        for ca in (0.1, 0.2):
            pts = [by.get((2, re_, ca, lz, 10)) for lz in (4.0, 8.0, 16.0)]
            if all(pts):
                fit = confinement_fit([p["Lz"] for p in pts], [p["D"] for p in pts])
                fits["confinement_2d"].append({"Re": re_, "Ca": ca, **fit, "D_inf_over_Ca": fit["D_inf"] / ca})
    for ca in (0.1, 0.2):
        for lz in (4.0, 8.0, 16.0):  # where both Re were run
            a, b = by.get((2, 1.0, ca, lz, 10)), by.get((2, 0.1, ca, lz, 10))
            if a and b:
                k = (a["D"] - b["D"]) / 0.9
                fits["inertia_2d"].append({"Ca": ca, "Lz": lz, "D_Re0": b["D"] - 0.1 * k, "dD_dRe": k,
                                           "D_Re0_over_Ca": (b["D"] - 0.1 * k) / ca})
    fits["theory_3d"] = theory_3d(re1_series_3d(), next((r for r in rows if r["dim"] == 3), None))
    return fits


def theory_3d(re1, low_re):
    """The paper's box (Ca = 0.2, lambda = 1) taken apart. Resolution: the Re = 1 series at Lz = 4 (R/dx 6, 8,
    10) gives the observed order and D(dx -> 0), hence the factor f_res = D(dx -> 0) / D(R/dx = 6), applied at
    the other points of R/dx = 6 (assumed the same there). Walls: D(Lz = 8) / D(Lz = 4) at Re = 1, R/dx = 6,
    against Shapira-Haber's ratio. Inertia: Re = 1 against Re = 0.1 at Lz = 8, R/dx = 6, D linear in Re."""
    fit = re1["fit"]
    d6 = re1["D"][re1["res"].index(6.0)]
    f_res = fit["D0"] / d6
    walls = re1["at_res6"][8.0] / re1["at_res6"][4.0]
    out = {"order": fit["order"], "D_Re1_Lz4_extrapolated": fit["D0"], "D_Re1_Lz4_res6": d6, "f_res": f_res,
           "walls_ratio_measured": walls,
           "walls_ratio_shapira_haber": float(confined_deformation(0.2, 8.0) / confined_deformation(0.2, 4.0)),
           "taylor": taylor_deformation(0.2), "shapira_haber_Lz4": float(confined_deformation(0.2, 4.0)),
           "shapira_haber_Lz8": float(confined_deformation(0.2, 8.0))}
    if low_re:
        k = (re1["at_res6"][8.0] - low_re["D"]) / (1.0 - low_re["Re"])
        d_re0_lz8 = low_re["D"] - low_re["Re"] * k
        inertia = re1["at_res6"][8.0] / d_re0_lz8  # D(Re = 1) / D(Re -> 0)
        out.update(dD_dRe=k, inertia_factor=inertia, low_re_steady=low_re["steady"],
                   D_Re0_Lz8=d_re0_lz8 * f_res, D_Re0_Lz4=fit["D0"] / inertia)
        out["D_Re0_Lz8_over_shapira_haber"] = out["D_Re0_Lz8"] / out["shapira_haber_Lz8"]
        out["D_Re0_Lz4_over_shapira_haber"] = out["D_Re0_Lz4"] / out["shapira_haber_Lz4"]
    return out


def re1_series_3d():
    """The Re = 1 clean drop in the same half box (fig2-clean, from rest, means over t in [5, 10] and [7, 10]):
    benchmarks/results/paper_cases-3d-convergence.json (Lz = 4, R/dx 6, 8, 10) and paper_cases-3d-walls.json
    (R/dx 6, Lz = 4 and 8)."""
    def load(name):
        data = json.loads((ROOT / "benchmarks" / "results" / name).read_text())
        return data["rows"] if isinstance(data, dict) else data

    conv = load("paper_cases-3d-convergence.json")
    walls = load("paper_cases-3d-walls.json")
    res = [float(r["case"].split("R/dx=")[1]) for r in conv]
    fit = richardson([1.0 / x for x in res], [r["D_mean"] for r in conv])
    at6 = {8.0 if "Lz=8" in r["case"] else 4.0: r["D_mean"] for r in walls}
    return {"res": res, "D": [r["D_mean"] for r in conv], "fit": fit, "at_res6": at6}


def markdown(rows, fits) -> str:
    lines = ["| dim | Re | Ca | Lz/R | R/dx | window | D (± s.e.) | drift | steady | D / theory | angle | wall s |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in sorted(rows, key=lambda r: (r["dim"], -r["Re"], r["Ca"], r["Lz"], r["res"])):
        ref = r["Ca"] if r["dim"] == 2 else confined_deformation(r["Ca"], r["Lz"])
        ref_name = "Ca" if r["dim"] == 2 else "S–H"
        lines.append(f"| {r['dim']} | {r['Re']:g} | {r['Ca']:g} | {r['Lz']:g} | {r['res']:g} | "
                     f"[{r['window'][0]:.3g}, {r['window'][1]:.3g}] | {r['D']:.4f} ± {r['D_sem']:.4f} | "
                     f"{r['D_drift']:+.4f} | {'yes' if r['steady'] else 'no'} | {r['D'] / ref:.3f} ({ref_name}) | "
                     f"{r['angle_deg']:.1f}° | {r['wall_s']:.0f} |")
    lines += ["", "2D confinement fits D(Lz) = D_inf [1 + c (R/Lz)^2] (R/dx = 10, least squares):", ""]
    for f in fits["confinement_2d"]:
        lines.append(f"- Re = {f['Re']:g}, Ca = {f['Ca']:g}: D_inf = {f['D_inf']:.4f} = {f['D_inf_over_Ca']:.3f} Ca, "
                     f"c = {f['c']:.3g}, largest residual {f['max_residual']:.4f}")
    lines += ["", "2D inertia, D(Re) = D_0 + k Re through Re = 1 and 0.1:", ""]
    for f in fits["inertia_2d"]:
        lines.append(f"- Ca = {f['Ca']:g}, Lz = {f['Lz']:g}: D_0 = {f['D_Re0']:.4f} = {f['D_Re0_over_Ca']:.3f} Ca, "
                     f"dD/dRe = {f['dD_dRe']:.4f}")
    t = fits["theory_3d"]
    lines += ["", "3D, Ca = 0.2, lambda = 1, half box (Taylor D_T = 0.219):", "",
              f"- resolution (Re = 1, Lz = 4, R/dx 6, 8, 10): order {t['order']:.2f}, D(dx -> 0) = "
              f"{t['D_Re1_Lz4_extrapolated']:.4f}; R/dx = 6 reads {1 / t['f_res']:.3f}x that",
              f"- walls (Re = 1, R/dx = 6): D(Lz = 8) / D(Lz = 4) = {t['walls_ratio_measured']:.3f}; Shapira–Haber "
              f"{t['walls_ratio_shapira_haber']:.3f}"]
    if "inertia_factor" in t:
        lines += [f"- inertia (Lz = 8, R/dx = 6; Re = 0.1 {'steady' if t['low_re_steady'] else 'NOT steady'}): "
                  f"dD/dRe = {t['dD_dRe']:.4f}, D(Re = 1) / D(Re -> 0) = {t['inertia_factor']:.3f}",
                  f"- Re -> 0, dx -> 0: Lz = 8: {t['D_Re0_Lz8']:.4f} = {t['D_Re0_Lz8_over_shapira_haber']:.3f}x "
                  f"Shapira–Haber ({t['shapira_haber_Lz8']:.4f}); Lz = 4: {t['D_Re0_Lz4']:.4f} = "
                  f"{t['D_Re0_Lz4_over_shapira_haber']:.3f}x Shapira–Haber ({t['shapira_haber_Lz4']:.4f})"]
    return "\n".join(lines) + "\n"


def plot(rows, path):
    fig, axes = figure(nrows=1, ncols=3, figsize=(15, 4.4), dpi=100)
    for r in rows:
        ax = axes[0] if r["dim"] == 2 else axes[1]
        ref = r["Ca"] if r["dim"] == 2 else taylor_deformation(r["Ca"])
        ax.plot(r["t"], np.array(r["D_t"]) / ref, lw=0.9, label=f"Re {r['Re']:g} Ca {r['Ca']:g} Lz {r['Lz']:g} "
                                                              f"R/dx {r['res']:g}")
    axes[0].set_ylabel("D / Ca (2D first-order theory)")
    axes[1].set_ylabel("D / D_Taylor (3D)")
    for ax, title in zip(axes[:2], ("2D", "3D half box")):
        ax.set_xlabel("t G")
        ax.set_title(title)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=6)
    ax = axes[2]
    for re_, marker in ((1.0, "o"), (0.1, "s")):
        for ca, color in ((0.1, "C0"), (0.2, "C1")):
            pts = sorted((r for r in rows if r["dim"] == 2 and r["Re"] == re_ and r["Ca"] == ca and r["res"] == 10),
                         key=lambda r: r["Lz"])
            if pts:
                ax.plot([1 / p["Lz"] for p in pts], [p["D"] / ca for p in pts], marker + "-", color=color,
                        label=f"2D Re {re_:g} Ca {ca:g}")
    lz = np.linspace(2.5, 40, 200)
    ax.plot(1 / lz, confined_deformation(0.2, lz) / 0.2, "k--", lw=1, label="3D Shapira–Haber / Ca (λ = 1)")
    for r in (r for r in rows if r["dim"] == 3):
        ax.plot(1 / r["Lz"], r["D"] / r["Ca"], "^", color="C3", ms=4 + r["res"] / 2)
    ax.axhline(1.0, color="0.5", lw=0.8)
    ax.axhline(taylor_deformation(1.0), color="0.5", lw=0.8, ls=":")
    ax.set_xlim(left=0)
    finish(fig, ax, path, "R / Lz", "D / Ca", "steady D against wall distance (3D: triangles, size ~ R/dx)")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--only", choices=("2d", "3d"), default=None)
    ap.add_argument("--analyse-only", action="store_true")
    ap.add_argument("--reverse", action="store_true", help="run the cases in reverse order (a second sweep)")
    ap.add_argument("--rerun-unfinished", action="store_true",
                    help="run again cases with a config.json but no summary.json (default: skip them, they may be "
                         "running in another sweep)")
    ap.add_argument("--work", default=str(ROOT / "runs" / "shear_theory"))
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results"))
    args = ap.parse_args()
    work = Path(args.work)
    todo = [c for c in cases() if args.only is None or c[0].startswith(args.only)]
    if args.reverse:  # a second sweep beside a first one: from the other end of the list
        todo.reverse()
    if not args.analyse_only:
        with ThreadPoolExecutor(args.jobs) as pool:
            list(pool.map(lambda c: run_case(c, work, args.rerun_unfinished), todo))
    rows = [steady(work / c[0]) for c in cases() if (work / c[0] / "summary.json").exists()]
    fits = analyse(rows)
    record = {**provenance("python benchmarks/shear_theory.py"), "rows": rows, "fits": fits}
    commit = record["commit"]
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "shear_theory.json").write_text(json.dumps(record, indent=1) + "\n")
    table = markdown(rows, fits)
    (out / "shear_theory.md").write_text(f"Clean drop in shear against theory (commit {commit})\n\n" + table)
    plot(rows, out / "shear_theory.png")
    print(table)


if __name__ == "__main__":
    main()
