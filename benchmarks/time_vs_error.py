"""Accuracy against resolution and against run time: convergence series and the time-against-error front.

Every point is a row of the validation table (tisph/studies/validate.py, the full rows) run at another resolution or
with other numerics, one process per run, one thread each, --jobs at a time:
  convergence  each row over R/dx: static drop 2D (10, 15, 20, 30) and 3D (6, 10), oscillating drop (10, 20),
               surface diffusion on the circle (10, 15, 20, 30) and the sphere (6, 10); the observed order p is
               the least-squares slope of log(error) on log(dx) (errors are |relative errors| against the exact
               values; a series whose error changes sign is marked, its order then means little);
  numerics     the 2D static drop at R/dx 10 and 20 with each kernel and h/dx (quintic 1.0 and 1.5, Wendland
               C2 at 1.2 and 1.5, C4 at 1.5 and 2.0), dt_factor 0.5 and 1.5, and f32 (the default's runs are shared with
               the convergence series and the validation table: a finished run of the same case in --work
               is reused, not run again).
  pysph        PySPH's own example of the same case (the equilibrium rod: La = 100, a 4R periodic box, equal
               densities and viscosities) with each of its five surface-tension schemes at R/dx 10 (and the
               Adami scheme, tisph's, also at 15), run by benchmarks/pysph_rod.py in PySPH's environment
               (--pysph-python, default $PYSPH_PYTHON or .pysph-venv/bin/python, made by `python
               benchmarks/pysph_env.py`; where it is missing the part is skipped with one line saying how to
               get it, and the other parts run), one after another
               after a one-step warm-up that compiles; error over the same window t in [5, 10] capillary
               times, measured the same way (a finished result in --work is reused); then tisph's default at
               the same resolutions again (`-with-pysph`, right after them), so that its wall time is taken
               under a load like the one the PySPH runs had.
Writes benchmarks/results/convergence.json/.png (error against R/dx, orders in the legend) and
time_vs_error.json/.png (error against wall time, the Pareto front of the static drop marked: the numerics
and pysph points), each with the commit. The wall times are of single-threaded runs sharing two cores
(compile included for tisph, whose offline cache makes it ~1 s; PySPH's is excluded by the warm-up).

    python benchmarks/time_vs_error.py [--parts convergence,numerics,pysph] [--quick] [--jobs 2] [--work DIR]
"""
import argparse
import dataclasses
import json
import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import add_pysph_python, figure, finish, pysph_missing, shown  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
SERIES = {"static-drop-2d": (10, 15, 20, 30), "static-drop-3d": (6, 10),
          "oscillating-drop-2d": (10, 20), "surface-diffusion-2d-k2": (10, 15, 20, 30),
          "surface-diffusion-3d-l2": (6, 10)}
QUICK_SERIES = {"static-drop-2d": (10, 15), "surface-diffusion-2d-k2": (10, 15)}
DEFAULT = "quintic h=1.0 (default)"  # its points are the static-drop-2d convergence series' (not run twice)
NUMERICS = {  # label: (--set overrides, extra options, resolutions)
    "quintic h=1.5": ({"h_factor": 1.5}, (), (10, 20)),
    "Wendland C2 h=1.2": ({"kernel": "wendland_c2", "h_factor": 1.2}, (), (10, 20)),
    "Wendland C2 h=1.5": ({"kernel": "wendland_c2", "h_factor": 1.5}, (), (10, 20)),
    "Wendland C4 h=1.5": ({"kernel": "wendland_c4", "h_factor": 1.5}, (), (10, 20)),
    "Wendland C4 h=2.0": ({"kernel": "wendland_c4", "h_factor": 2.0}, (), (10,)),
    "quintic dt_factor=0.5": ({"dt_factor": 0.5}, (), (10, 20)),
    "quintic dt_factor=1.5": ({"dt_factor": 1.5}, (), (10, 20)),
    "quintic f32": ({}, ("--precision", "f32"), (10, 20)),
}
NUMERICS_RES = (10, 20)  # of the default
PYSPH = {"morris": (10,), "tvf": (10,), "adami_stress": (10,), "adami": (10, 15), "shadloo": (10,)}
PYSPH_WINDOW = (5.0, 10.0)  # capillary times, as the static-drop-2d row


def full_rows():
    from tisph.studies.validate import rows

    return {c.name: c for c in rows(quick=False)}


def jobs(parts, quick):
    """(part, label, case) of every run."""
    base = full_rows()
    out = []
    def at(name, res):  # the row at another resolution; at its own, the row itself (so its run is shared)
        return base[name] if res == base[name].res else dataclasses.replace(base[name], name=f"{name}-res{res}",
                                                                           res=res)

    if "convergence" in parts:
        for name, resolutions in (QUICK_SERIES if quick else SERIES).items():
            for res in resolutions:
                out.append(("convergence", name, at(name, res)))
    if "numerics" in parts:
        static = base["static-drop-2d"]
        for label, (overrides, options, resolutions) in NUMERICS.items():
            for res in (resolutions[:1] if quick else resolutions):
                tag = label.replace(" ", "_").replace("=", "").replace("(", "").replace(")", "")
                out.append(("numerics", label, dataclasses.replace(
                    static, name=f"static-2d-{tag}-res{res}", res=res, overrides={**static.overrides, **overrides},
                    options=options)))
        for res in (NUMERICS_RES[:1] if quick else NUMERICS_RES):  # last: usually run by then in --work
            out.append(("numerics", DEFAULT, at("static-drop-2d", res)))
    return out


BLOCKS = 8  # the window mean's standard error from BLOCKS block means (the series is correlated in time)


def window_stats(dp, exact) -> dict:
    """Fluctuation (std / exact) of a Laplace-jump series over the window, and the standard error of its mean
    relative to exact, from BLOCKS consecutive block means (a mean error below about twice this is noise)."""
    from tisph.analysis.diagnostics import block_standard_error

    dp = np.asarray(dp, float)
    return {"fluctuation": float(dp.std() / exact), "error_se": block_standard_error(dp, BLOCKS) / exact}


def runnable_parts(parts: list, pysph_python) -> tuple[list, list]:
    """(the parts to run, a line for each one skipped): pysph needs its peer's environment (pysph_missing);
    the other parts run."""
    problem = pysph_missing(pysph_python) if "pysph" in parts else None
    if problem is None:
        return list(parts), []
    return [p for p in parts if p != "pysph"], [f"time_vs_error: skipping part pysph: {problem}"]


def pysph_row(python, scheme, res, work: Path) -> dict:
    """One PySPH point: the example run by benchmarks/pysph_rod.py (reused when its result exists). It runs from
    the repository root; the command it records names paths inside the repository relative to it."""
    out = work / f"pysph-rod-{scheme}-res{res:g}"
    result = out / "result.json"
    script = "benchmarks/pysph_rod.py"
    args = ["--scheme", scheme, "--nx", str(int(4 * res)), "--tf", str(PYSPH_WINDOW[1] * 0.125)]
    command = " ".join([shown(python), script, *args, "--out", shown(out)])
    if not (result.exists() and json.loads(result.read_text()).get("command") == command):
        env = dict(os.environ, OMP_NUM_THREADS="1")
        for extra in (["--max-steps", "1", "--out", shown(work / f"pysph-rod-{scheme}-warmup")],
                      ["--out", shown(out)]):
            proc = subprocess.run([shown(python), script, *args, *extra], env=env, capture_output=True,
                                  text=True, cwd=ROOT)
            if proc.returncode != 0:
                return {"case": out.name, "status": f"failed ({proc.returncode}): {proc.stderr.strip()[-300:]}"}
        result.write_text(json.dumps(json.loads(result.read_text()) | {"command": command}) + "\n")
    r = json.loads(result.read_text())
    t, dp = np.array(r["t"]), np.array(r["laplace_dp"])
    late = (t >= PYSPH_WINDOW[0] - 1e-9) & (t <= PYSPH_WINDOW[1] + 1e-9)
    exact = r["laplace_dp_exact"]
    return {"case": out.name, "status": "ok", "res": res, "measured": float(dp[late].mean()), "exact": exact,
            "error": float(abs(dp[late].mean() - exact) / exact), **window_stats(dp[late], exact),
            "error_example_measure": float(abs(np.mean(np.array(r["laplace_dp_example"])[late]) - exact) / exact),
            "wall_s": r["wall_s"], "steps": r["steps"], "pysph_version": r["pysph_version"], "command": command}


def report(row: dict, part: str, label: str) -> dict:
    """The row with its part, label and signed error (measured - exact) / exact, and one progress line."""
    row.update(part=part, label=label)
    if "error" in row:
        row["signed_error"] = (row["measured"] - row["exact"]) / row["exact"] if row["exact"] else row["error"]
    print(json.dumps({k: row.get(k) for k in ("case", "status", "error", "wall_s")}), flush=True)
    return row


def observed_order(points):
    """Least-squares slope of log|error| on log(dx), and whether the signed error changed sign."""
    res = np.array([p["res"] for p in points], float)
    err = np.array([p["error"] for p in points], float)
    ok = err > 0
    if ok.sum() < 2:
        return None
    slope = np.polyfit(np.log(1.0 / res[ok]), np.log(err[ok]), 1)[0]
    signed = np.array([p["signed_error"] for p in points])
    return {"order": float(slope), "sign_change": bool(signed.min() < 0 < signed.max())}


def pareto(points):
    """The points no other point beats in both wall time and error."""
    return [p for p in points if not any(q["wall_s"] <= p["wall_s"] and q["error"] <= p["error"] and q is not p
                                         and (q["wall_s"] < p["wall_s"] or q["error"] < p["error"]) for q in points)]


def plot_convergence(groups, orders, path):
    fig, ax = figure(figsize=(7.5, 5), dpi=110)
    for name, pts in groups.items():
        o = orders.get(name)
        label = name + (f" (order {o['order']:.2f}{', sign changes' if o['sign_change'] else ''})" if o else "")
        ax.loglog([p["res"] for p in pts], [p["error"] for p in pts], "o-", label=label)
    r = np.array([6.0, 40.0])
    ax.loglog(r, 0.3 / r, "k:", lw=0.8, label="first order")
    ax.loglog(r, 3.0 / r**2, "k--", lw=0.8, label="second order")
    finish(fig, ax, path, "R / dx", "|relative error| against the exact value",
           "tisph: convergence of the validation cases")


def plot_front(groups, front, path):
    """Error against wall time per variant, and the front (sorted by wall time)."""
    fig, ax = figure(figsize=(8, 5.5), dpi=110)
    from matplotlib import colormaps

    palette = colormaps["tab20"]
    for k, (label, pts) in enumerate(groups.items()):
        style = "s--" if label.startswith("PySPH") else "o-"  # PySPH's schemes: squares, dashed
        line, = ax.loglog([p["wall_s"] for p in pts], [p["error"] for p in pts], style, ms=4, label=label,
                          color=palette(k % 20))
        se = np.array([p.get("error_se", 0.0) for p in pts])
        err = np.array([p["error"] for p in pts])
        ax.errorbar([p["wall_s"] for p in pts], err, yerr=[np.minimum(se, 0.9 * err), se], fmt="none",
                    ecolor=line.get_color(), elinewidth=0.8, capsize=2)  # the window mean's standard error
        for p in pts:
            ax.annotate(f"{p['res']:g}", (p["wall_s"], p["error"]), textcoords="offset points", xytext=(3, 3),
                        fontsize=6)
    ax.loglog([p["wall_s"] for p in front], [p["error"] for p in front], "k-", lw=2, alpha=0.35, label="front")
    finish(fig, ax, path, "wall time per run [s] (one thread; tisph compile included, PySPH's excluded)",
           "Laplace jump |relative error|, t in [5, 10] (bars: standard error of the mean)",
           "2D static drop / PySPH's rod: error against run time (labels: R/dx)")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--parts", default="convergence,numerics,pysph")
    add_pysph_python(ap)
    ap.add_argument("--quick", action="store_true", help="two resolutions of two series, one of each variant")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--work", default=str(ROOT / "runs" / "validate-full" / "runs"),
                    help="run folders; a run of exactly the same case found there is reused (the default is where "
                         "`python -m tisph validate --out runs/validate-full` leaves its rows)")
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results"))
    args = ap.parse_args()
    from tisph.studies.jobs import provenance
    from tisph.studies.validate import run_case

    parts, skipped = runnable_parts(args.parts.split(","), args.pysph_python)
    for line in skipped:
        print(line, file=sys.stderr, flush=True)
    if not parts:
        return 1  # nothing left to run
    todo = jobs(parts, args.quick)
    work = Path(args.work)
    work.mkdir(parents=True, exist_ok=True)
    with ThreadPoolExecutor(args.jobs) as pool:
        rows = list(pool.map(lambda j: run_case(j[2], work, 1, reuse=True), todo))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    record = provenance("python benchmarks/time_vs_error.py")
    for (part, label, case), row in zip(todo, rows):
        report(row, part, label)
    if "pysph" in parts:
        for scheme, resolutions in PYSPH.items():
            for res in resolutions[:1] if args.quick else resolutions:
                rows.append(report(pysph_row(args.pysph_python, scheme, res, work), "pysph", f"PySPH {scheme}"))
        static = full_rows()["static-drop-2d"]
        for res in sorted({r for rs in PYSPH.values() for r in (rs[:1] if args.quick else rs)}):
            case = dataclasses.replace(static, name=f"static-drop-2d-res{res:g}-with-pysph", res=res)
            rows.append(report(run_case(case, work, 1, reuse=True), "pysph", f"{DEFAULT}, beside PySPH"))
    for r in rows:  # tisph's static drop: the same statistics over its window (the second half, t in [5, 10])
        csv_path = work / r["case"] / "diagnostics.csv"
        if "error" in r and "fluctuation" not in r and r.get("scene") == "static_drop" and csv_path.exists():
            from tisph.io.results import read_diagnostics

            col = read_diagnostics(csv_path)
            late = col["t"] >= col["t"][-1] / 2  # the scene's own window (StaticDrop.metrics)
            r.update(window_stats(col["laplace_dp"][late], r["exact"]))
    done = [r for r in rows if "error" in r]

    def by_label(part):
        groups = {}
        for r in (r for r in done if r["part"] == part):
            groups.setdefault(r["label"], []).append(r)
        return groups

    if "convergence" in parts:
        groups = by_label("convergence")
        orders = {name: observed_order(pts) for name, pts in groups.items()}
        (out / "convergence.json").write_text(json.dumps({**record, "orders": orders, "rows": groups}, indent=1) + "\n")
        plot_convergence(groups, {k: v for k, v in orders.items() if v}, out / "convergence.png")
    if "numerics" in parts or "pysph" in parts:
        groups = by_label("numerics") | by_label("pysph")
        front = sorted(pareto([p for pts in groups.values() for p in pts]), key=lambda p: p["wall_s"])
        (out / "time_vs_error.json").write_text(json.dumps(
            {**record, "front": [p["case"] for p in front], "rows": groups}, indent=1) + "\n")
        plot_front(groups, front, out / "time_vs_error.png")
    failed = [r["case"] for r in rows if "error" not in r]
    if failed:
        print(f"failed runs: {', '.join(failed)}", file=sys.stderr)
    print(f"wrote the {' and '.join(parts)} results to {out}")


if __name__ == "__main__":
    sys.exit(main())
