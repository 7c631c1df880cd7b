"""Stress matrix (issues 6, 11): where does the solver stay stable, and how well does it conserve?

    python benchmarks/stability.py [--quick] [--only SPEC ...] [--workers N] [--out DIR] [--results DIR]
                                   [--scheduler ADDRESS] [--report-only]

The matrix is the sweep specs sweeps/stability-*.toml (SPECS), each run by the sweep engine as `python -m
tisph sweep SPEC --out OUT/SPEC` (docs/sweeps.md): every case an ordinary run directory
OUT/SPEC/cases/NAME, one Taichi thread each, `--workers` cases at a time or on a Dask cluster, resumable (the
same command again continues where an interrupted one stopped; a finished case is not rerun). Then each case's
folder is read and the record written to RESULTS/stability.json and stability.png (RESULTS: benchmarks/results
for the whole matrix; the --out folder for --quick and --only, so a partial run never replaces the full one).

The matrix, 204 cases of the drop in shear (shear_drop, the 8R x 4R box, walls started impulsively but for four
cases), each spec with the end time its time scales allow (every spec's comment says why), and the CPU time
estimated for one core:
    stability-2d             55  R/dx 5, T 5      Ca 0.01 - 5 x Re 0.1 - 100 at lambda 1 and 0.01, lambda 100
                                                  at Re 10, 100, density ratio 0.1, 10 x Re and x lambda, the
                                                  linear initial flow                                   ~23 min
    stability-2d-numerics    36  R/dx 5, T 5      dt_factor 0.5, 1.5 x Ca x Re, density_variation 0.001 - 0.05,
                                                  kernel (quintic, Wendland C2, C4) x h_factor 1 - 2, the
                                                  reproducing curvature                                 ~10 min
    stability-2d-surfactant  24  R/dx 5, T 2      Gamma0 1: Pe_s 0.01 - 1e4 x beta 0 - 0.99 (alpha_hat_ratio
                                                  = 1/(1 - beta Gamma0)), the Pe_s ends x Ca x Re       ~14 min
    stability-2d-stiff       26  R/dx 5, T 0.25   Re 0.01 x Ca x lambda, lambda 100 at Re 1, density ratio
                                                  1000 x Re and 0.001 at Re 100, dt_factor 0.05 x Ca x Re  ~11 min
    stability-2d-stiffest     8  R/dx 5, T 0.002  lambda 100 at Re 0.01, 0.1; density ratio 0.001 at Re 0.01, 1
                                                  (2e5 - 2e7 steps per time unit)                        ~4 min
    stability-2d-long         3  R/dx 4, T 100    Re 1, 10, and with surfactant (Pe_s 10, beta 1/3)      ~9 min
    stability-2d-res2        28  R/dx 2, T 5      Ca x Re x lambda corners, density ratio x Re, dt_factor 1.5
                                                                                                       ~4.5 min
    stability-2d-res10        8  R/dx 10, T 2     Ca x Re corners, lambda ends at Re 100                 ~3 min
    stability-2d-res20        3  R/dx 20, T 0.5   Ca 0.2 at Re 1, 100; Ca 5                              ~2 min
    stability-3d             13  R/dx 4, T 1      3D half domain: Ca x Re, lambda and density ratio ends at
                                                  Re 100, surfactant, dt_factor 1.5                      ~7 min
    total                   204                                                          ~5300 s = 1.5 h CPU
(ranges: the scene's own, `python -m tisph scenes`, except beta <= 0.99, where alpha_hat_ratio reaches its
upper end 100.) The estimate: each case's steps T / dt from its prepared time-step limits (at |v| = the wall
speed), times a CPU cost per step fitted to 14 timed runs on one Taichi thread (2.2 ms + 1.4 us per particle in
2D, times h_factor^2; 2.5 ms + 6 us per particle in 3D; with surfactant 1.75x that plus 0.8 ms per surfactant
sub-step), plus 5.5 s per case (interpreter, Taichi start and compile, output). It errs high: three cases of
the matrix, timed through the sweep engine, took 75 - 85 % of theirs (the first of stability-2d, 31 822 steps,
90 s for 121; of stability-3d 71 s for 89; of stability-2d-stiffest 17 s for 20), so ~1.2 h is likely; on two
cores, --workers 2, about half the wall time. stability.json records the CPU time each spec took (cpu_s, of
the local runs) to check it against.
--quick runs sweeps/stability-quick.toml instead (R/dx 3, T 0.5, three cases: one stable, one the density
check must stop, one with surfactant; ~20 s CPU).

Per case: outcome 'stable' (status ok: reached T) or 'failed' (status failed, exit 3) with the check that
stopped it, the step and the time ('error' for a case that ended otherwise, with its message; 'not run');
conservation errors from the diagnostics and the end state (the last output's state: checkpoint.npz, or
state_last_good.npz of a failed run):
    volume:     what the densities say of the mass. Particle masses m_i are constant, so sum m_i is exact by
                construction; the volumes V_i = m_i / rho_i are not: |sum V_i / V_box - 1| at the end (the
                fluid's mean compression: the mass the density field holds against the box) and the largest
                |V_drop(t) / V_drop(0) - 1| of the drop (`drop_volume`, the drop's mass held at its density);
    momentum:   |sum m v| along the periodic x axis over (sum m) U, with U the wall speed (the symmetric shear
                cell has zero net x momentum; fully periodic boxes conserve it exactly);
    surfactant: relative drift of the total surfactant mass;
and the worst density error |rho/rho0 - 1| and the largest speed over the flow scale U (spurious currents for
drops at rest, overshoot above the wall speed in shear).

Exit codes: 0 every case finished (stable or failed: a blow-up is a result of the matrix), 1 a case ended
otherwise, 2 bad input (a spec or folder the sweep refuses; its message is printed), 130 interrupted (the same
command resumes).
"""
from __future__ import annotations

import argparse
import json
import math
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tisph.io import checkpoint  # noqa: E402
from tisph.model.setup import FLUID  # noqa: E402
from tisph.scenes import SCENES  # noqa: E402
from tisph.studies.jobs import provenance  # noqa: E402

RESULTS = ROOT / "benchmarks" / "results"
SWEEPS = ROOT / "sweeps"
SPECS = ("stability-2d", "stability-2d-numerics", "stability-2d-surfactant", "stability-2d-stiff",
         "stability-2d-stiffest", "stability-2d-long", "stability-2d-res2", "stability-2d-res10",
         "stability-2d-res20", "stability-3d")
QUICK = ("stability-quick",)
MEASURES = {"fluid_volume_rel_error": "fluid volume |sum V / V_box - 1|",
            "drop_volume_rel_drift": "drop volume drift",
            "momentum_x_rel": "x momentum / (sum m) U",
            "surfactant_rel_drift": "|surfactant mass drift|",
            "density_error_max": "density error max",
            "max_speed_over_U": "max speed / U"}


def run_sweep(spec: str, out: Path, workers: int, scheduler: str | None, report_only: bool) -> int:
    """`python -m tisph sweep` of one spec into out/SPEC (its progress on stderr; of its stdout, the table,
    only the closing line is shown); the sweep's exit code."""
    args = [sys.executable, "-m", "tisph", "sweep", str(SWEEPS / f"{spec}.toml"), "--out", str(out / spec)]
    args += ["--map-only"] if report_only else ["--scheduler", scheduler] if scheduler else ["--workers", str(workers)]
    env = dict(os.environ, TI_SKIP_VERSION_CHECK="ON",
               PYTHONPATH=os.pathsep.join(filter(None, (str(ROOT), os.environ.get("PYTHONPATH")))))
    proc = subprocess.run(args, env=env, stdout=subprocess.PIPE, text=True)
    print((proc.stdout.strip().splitlines() or [""])[-1], flush=True)
    return proc.returncode


def finite(x):
    return None if x is None or not math.isfinite(x) else float(x)


def diagnostics(folder: Path) -> np.ndarray:
    """diagnostics.csv as a structured array of floats (text columns, e.g. the regime, read as NaN)."""
    return np.atleast_1d(np.genfromtxt(folder / "diagnostics.csv", delimiter=",", names=True, dtype=float))


def end_state(folder: Path, failed: bool) -> dict:
    """The state of the last output row: state_last_good.npz of a failed run, else the final checkpoint's."""
    if failed:
        with np.load(folder / "state_last_good.npz") as s:
            return {k: s[k] for k in s.files}
    return checkpoint.load(folder / checkpoint.NAME)[1]


def measures(folder: Path, config: dict, failed: bool) -> dict:
    """The conservation errors of the docstring from a run directory."""
    rows, derived = diagnostics(folder), config["derived"]
    U = derived["u_wall"] or 1.0
    end = end_state(folder, failed)
    fluid = end["kind"] == FLUID
    mass = end["rho"][fluid] * end["vol"][fluid]  # m_i = rho_i V_i
    box_volume = derived["n_fluid"] * derived["dx"] ** config["dim"]  # the lattice fills the fluid domain
    out = {"fluid_volume_rel_error": finite(abs(float(end["vol"][fluid].sum()) / box_volume - 1.0)),
           "momentum_x_rel": finite(abs(float(np.sum(mass * end["v"][fluid, 0]))) / (float(np.sum(mass)) * U)),
           "density_error_max": finite(float(np.nanmax(rows["density_error_max"]))),
           "max_speed_over_U": finite(float(np.nanmax(rows["max_speed"])) / U),
           "t_reached": float(rows["t"][-1])}
    names = rows.dtype.names
    if "drop_volume" in names:
        drop = rows["drop_volume"]
        out["drop_volume_rel_drift"] = finite(float(np.nanmax(np.abs(drop / drop[0] - 1.0))))
    if "surfactant_mass" in names:
        sm = rows["surfactant_mass"]
        out["surfactant_rel_drift"] = finite(float(sm[-1] / sm[0] - 1.0))
    if "D" in names:
        out["D_final"] = finite(float(rows["D"][-1]))
    return out


def check_name(failure: str) -> str:
    """The check that stopped a run: 'density check' of 'density check: density error ...'; the neighbour
    list's overflow has no such prefix."""
    head = failure.split(":")[0]
    return head if head.endswith(" check") else "neighbour overflow"


def case_record(spec: str, row: dict, out: Path) -> dict:
    """One case of a sweep (its row in sweep.json) read from its folder; JSON-safe (no NaN: missing or
    non-finite values are None)."""
    folder = out / spec / row["dir"]
    config = json.loads((folder / "config.json").read_text()) if (folder / "config.json").is_file() else None
    record = {"spec": spec, "case": row["case"], "status": row["status"], "exit_code": row["exit_code"]}
    if config:
        defaults = SCENES[config["scene"]].resolve({})
        record |= {"dim": config["dim"], "res": config["res"], "t_end": config["t_end"],
                   "set": {k: v for k, v in config["parameters"].items() if v != defaults[k]}}
    if row["status"] not in ("ok", "failed"):  # 'error' (with the sweep's message), 'not run', 'interrupted'
        return record | {"outcome": row["status"], "cause": row["message"]}
    summary = json.loads((folder / "summary.json").read_text())
    failed = row["status"] == "failed"
    record |= {"outcome": "failed" if failed else "stable", "steps": summary["steps"], "n_fluid": summary["n_fluid"],
               "wall_s": round(summary["wall_s"], 2), "regime": summary.get("regime"),
               "cause": check_name(summary["failure"]) if failed else None,
               "t_stop": summary["t"] if failed else None, "failure": summary.get("failure")}
    return record | measures(folder, config, failed)


def run_matrix(specs, out: Path, workers: int = 1, scheduler: str | None = None, report_only: bool = False):
    """Every spec through the sweep, then every case's record: (records, per-spec summary, exit code 0 or 1);
    SystemExit with the sweep's exit code if it refused a spec (2) or was interrupted (130)."""
    records, summary, code = [], {}, 0
    for spec in specs:
        usage = resource.getrusage(resource.RUSAGE_CHILDREN)
        start = time.perf_counter()
        rc = run_sweep(spec, out, workers, scheduler, report_only)
        if rc not in (0, 1):  # 2: the spec or the folders refused (nothing ran); 130: interrupted
            raise SystemExit(rc)
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        rows = json.loads((out / spec / "sweep.json").read_text())["rows"]
        cases = [case_record(spec, row, out) for row in rows]
        counts = {k: sum(c["outcome"] == k for c in cases) for k in ("stable", "failed")}
        counts["unfinished"] = len(cases) - counts["stable"] - counts["failed"]
        summary[spec] = {"spec": f"sweeps/{spec}.toml", "folder": str(out / spec), "cases": len(cases), **counts,
                         "wall_s": round(time.perf_counter() - start, 1),
                         "cpu_s": round(after.ru_utime + after.ru_stime - usage.ru_utime - usage.ru_stime, 1)}
        records += cases
        code = max(code, 1 if counts["unfinished"] else 0)
    return records, summary, code


def describe(r: dict) -> str:
    def f(key):
        v = r.get(key)
        return "-" if v is None else f"{v:.3g}"

    head = f"{r['spec']:<24} {r['case']:<48} {r['outcome']:<7}"
    if r["outcome"] not in ("stable", "failed"):
        return f"{head} {r.get('cause') or ''}"
    stop = f"{r['cause']} at step {r['steps']}, t = {r['t_stop']:.4g}" if r["outcome"] == "failed" else ""
    return (f"{head} {stop:<36} rho_err={f('density_error_max')} v/U={f('max_speed_over_U')} "
            f"V={f('fluid_volume_rel_error')} V_drop={f('drop_volume_rel_drift')} p_x={f('momentum_x_rel')} "
            f"surf={f('surfactant_rel_drift')}")


def draw(records: list, summary: dict, path: Path):
    """Ca x Re outcomes of the clean drop at lambda = 1 (2D, at R/dx = 5 in the full matrix), outcomes per
    spec, and every case's conservation errors (failed cases shaded)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(14, 10))
    grid = fig.add_gridspec(2, 2, height_ratios=(1, 1.15), width_ratios=(1, 1.2))
    ax = fig.add_subplot(grid[0, 0])
    clean = [r for r in records if r.get("dim") == 2 and set(r["set"]) <= {"Ca", "Re"}]
    res = max({r["res"] for r in clean}, key=[r["res"] for r in clean].count, default=None)
    base = [r for r in clean if r["res"] == res]  # at the resolution with the most such cases
    t_max = max((r["t_end"] for r in base), default=0)
    defaults = SCENES["shear_drop"].resolve({})
    for r in base:
        ca, re = (r["set"].get(k, defaults[k]) for k in ("Ca", "Re"))
        ok = r["outcome"] == "stable"
        ax.scatter([ca], [re], s=110, c="tab:green" if ok else "tab:red" if r["outcome"] == "failed" else "gray",
                   marker="o" if ok else "X", edgecolors="k" if r["t_end"] == t_max else "none")
        label = "" if ok else f"{r['cause']}" + (f" t={r['t_stop']:.3g}" if r["outcome"] == "failed" else "")
        if r["t_end"] != t_max:
            label = f"T={r['t_end']:g} " + label
        if label:
            ax.annotate(label, (ca, re), xytext=(7, -3), textcoords="offset points", fontsize=6)
    ax.set(xscale="log", yscale="log", xlabel="Ca", ylabel="Re",
           title=f"clean drop, lambda = 1, 2D R/dx = {res}: green stable, red stopped (T = {t_max:g} unless marked)"
           if base else "no clean drop in this run varied in Ca and Re alone")
    ax.title.set_fontsize(8)

    ax = fig.add_subplot(grid[0, 1])
    names = list(summary)
    for k, (key, colour) in enumerate((("stable", "tab:green"), ("failed", "tab:red"), ("unfinished", "gray"))):
        left = [sum(summary[s][q] for q in ("stable", "failed", "unfinished")[:k]) for s in names]
        ax.barh(range(len(names)), [summary[s][key] for s in names], left=left, color=colour, label=key)
    runs = {r["spec"]: r for r in records if "res" in r}
    ax.set_yticks(range(len(names)),
                  [f"{s}  (R/dx {runs[s]['res']}, T {runs[s]['t_end']:g})" if s in runs else s for s in names],
                  fontsize=7)
    ax.invert_yaxis()
    ax.set(xlabel="cases", title="outcome per spec")
    ax.legend(fontsize=7, loc="lower right")

    ax = fig.add_subplot(grid[1, :])
    x = np.arange(len(records))
    for key, label in MEASURES.items():
        y = np.array([abs(r[key]) if r.get(key) is not None else np.nan for r in records], dtype=float)
        ax.scatter(x, np.maximum(y, 1e-17), s=9, label=label)
    for i, r in enumerate(records):
        if r["outcome"] != "stable":
            ax.axvspan(i - 0.5, i + 0.5, color="tab:red" if r["outcome"] == "failed" else "gray", alpha=0.3, lw=0)
    edges = np.flatnonzero([i == 0 or records[i]["spec"] != records[i - 1]["spec"] for i in x])
    for e in edges[1:]:
        ax.axvline(e - 0.5, color="k", lw=0.6)
    ax.set_xticks((edges + np.append(edges[1:], len(records))) / 2 - 0.5,
                  [records[e]["spec"].replace("stability-", "") for e in edges], fontsize=7, rotation=20)
    ax.set(yscale="log", xlim=(-0.5, len(records) - 0.5), ylabel="relative error (0 drawn at 1e-17)",
           title="conservation per case, grouped by spec (red: failed, at its last good state; grey: unfinished)")
    ax.legend(fontsize=7, ncol=3, loc="lower left")
    fig.suptitle(f"tisph stress matrix: {len(records)} cases, "
                 f"{sum(r['outcome'] == 'stable' for r in records)} stable, "
                 f"{sum(r['outcome'] == 'failed' for r in records)} stopped by a check")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="only sweeps/stability-quick.toml (three cases, ~30 s)")
    p.add_argument("--only", nargs="+", choices=SPECS, metavar="SPEC", help=f"these specs only: {', '.join(SPECS)}")
    p.add_argument("--workers", type=int, default=1, metavar="N", help="cases at a time (default 1)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS", help="run the cases on this Dask cluster")
    p.add_argument("--out", default=str(ROOT / "runs" / "stability"), help="case folders: OUT/SPEC/cases/NAME")
    p.add_argument("--results", default=None,
                   help="folder for stability.json and .png (default benchmarks/results; OUT for --quick, --only)")
    p.add_argument("--report-only", action="store_true", help="run nothing: the report from the folders in OUT")
    args = p.parse_args(argv)
    specs = QUICK if args.quick else tuple(args.only or SPECS)
    out = Path(args.out)
    start = time.perf_counter()
    try:
        records, summary, code = run_matrix(specs, out, args.workers, args.scheduler, args.report_only)
    except KeyboardInterrupt:
        print(f"interrupted; the same command resumes the matrix ({out})", file=sys.stderr)
        return 130
    for r in records:
        print(describe(r), flush=True)
    results = Path(args.results or (out if args.quick or args.only else RESULTS))
    results.mkdir(parents=True, exist_ok=True)
    record = {**provenance("python benchmarks/stability.py"), "specs": summary, "cases": records,
              "wall_s": round(time.perf_counter() - start, 1), "cpus": os.cpu_count(), "workers": args.workers}
    (results / "stability.json").write_text(json.dumps(record, indent=1, allow_nan=False) + "\n")
    draw(records, summary, results / "stability.png")
    for spec, s in summary.items():
        print(f"{spec:<24} {s['cases']:>4} cases: {s['stable']} stable, {s['failed']} failed, "
              f"{s['unfinished']} unfinished; {s['wall_s']:.0f} s wall, {s['cpu_s']:.0f} s CPU")
    print(f"wrote {results / 'stability.json'}, {results / 'stability.png'}")
    return code


if __name__ == "__main__":
    sys.exit(main())
