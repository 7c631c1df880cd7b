"""The time-step front on the cases that cost the most: steps and wall time against the error each setting makes.

Each case is a preset run by `python -m tisph run` (one process, --threads Taichi threads, one at a time, so
the wall times compare), once at the reference settings and once per variant; the error is the variant's
difference from the reference run of the same case (not from an exact value: the question is what the time
step costs in accuracy, at one resolution):
  shear-3d-clean  fig2-clean, 3D, R/dx 5, half box, t = 5: D and the inclination, means over t in [3, 5];
  shear-3d-laden  fig2-surfactant, the same;
  breakup-3d      fig4-clean (Ca 0.4, the 18R box), 3D, R/dx 6, half box, t = 5: D, angle over [3, 5]
                  (the issue's comparison case); with --t-end 35 also the pinch time (the first output time
                  with two or more droplets) and the droplet count at the end;
  shear-2d        fig2-clean, 2D, R/dx 20, t = 10: D, angle over [5, 10] (the viscous limit binds here:
                  0.125 h^2/nu is 0.56x the CFL limit).
The reference is the numerics before the per-limit factors (REFERENCE: every factor 1, density_variation 1 %),
written out, so that it stays the same when the defaults change; `defaults` is the code's current defaults.
A variant passes when |D - D_ref| <= 1 % of D_ref, and the pinch time (where measured) is within 0.5.
Writes benchmarks/results/step_front.json (with the commit and every run's command) and step_front.png (the
relative D change against wall time, per case, the passing variants filled).

    python benchmarks/step_front.py [--cases shear-3d-clean,...] [--variants reference,cfl3,...] [--work DIR]
        [--threads 1]   (the committed result: --threads 1, two cases at a time sharing the 2 cores)
"""
import argparse
import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import figure, finish  # noqa: E402
from tisph.io.results import read_diagnostics  # noqa: E402
from tisph.studies.jobs import provenance, recorded_run, tisph_process  # noqa: E402

CASES = {  # name: (preset, dim, res, --set, t_end, window)
    "shear-3d-clean": ("fig2-clean", 3, 5, {"half_y": "true"}, 5.0, (3.0, 5.0)),
    "shear-3d-laden": ("fig2-surfactant", 3, 5, {"half_y": "true"}, 5.0, (3.0, 5.0)),
    "breakup-3d": ("fig4-clean", 3, 6, {"half_y": "true"}, 5.0, (3.0, 5.0)),
    "shear-2d": ("fig2-clean", 2, 20, {}, 10.0, (5.0, 10.0)),
}
REFERENCE = {"dt_factor": 1.0, "cfl_factor": 1.0, "viscous_factor": 1.0, "capillary_factor": 1.0,
             "surfactant_factor": 1.0, "density_variation": 0.01}
VARIANTS = {  # label: (--set over REFERENCE, extra options); "defaults" sets nothing
    "reference": (REFERENCE, ()),
    "defaults": ({}, ()),
    "dt1.5": ({**REFERENCE, "dt_factor": 1.5}, ()),
    "cfl2": ({**REFERENCE, "cfl_factor": 2.0}, ()),
    "cfl3": ({**REFERENCE, "cfl_factor": 3.0}, ()),
    "cfl4": ({**REFERENCE, "cfl_factor": 4.0}, ()),
    "cfl3-cap1.5": ({**REFERENCE, "cfl_factor": 3.0, "capillary_factor": 1.5}, ()),
    "cfl3-visc2-cap2": ({**REFERENCE, "cfl_factor": 3.0, "viscous_factor": 2.0, "capillary_factor": 2.0}, ()),
    "cfl3-visc3-cap1.5-surf3": ({**REFERENCE, "cfl_factor": 3.0, "viscous_factor": 3.0, "capillary_factor": 1.5,
                                 "surfactant_factor": 3.0}, ()),
    "cfl3-visc2-cap1.5-surf3": ({**REFERENCE, "cfl_factor": 3.0, "viscous_factor": 2.0, "capillary_factor": 1.5,
                                 "surfactant_factor": 3.0}, ()),
    "cfl4-visc3-cap2": ({**REFERENCE, "cfl_factor": 4.0, "viscous_factor": 3.0, "capillary_factor": 2.0}, ()),
    "delta2": ({**REFERENCE, "density_variation": 0.02}, ()),
    "delta3": ({**REFERENCE, "density_variation": 0.03}, ()),
    "delta5": ({**REFERENCE, "density_variation": 0.05}, ()),
    "cfl2-delta2-visc2-cap2": ({**REFERENCE, "cfl_factor": 2.0, "density_variation": 0.02, "viscous_factor": 2.0,
                                "capillary_factor": 2.0}, ()),
    "f32": (REFERENCE, ("--precision", "f32")),
    "wendland_c2-h1.5": ({**REFERENCE, "kernel": "wendland_c2", "h_factor": 1.5}, ()),
    "wendland_c4-h2": ({**REFERENCE, "kernel": "wendland_c4", "h_factor": 2.0}, ()),
}
NEW_DEFAULTS = "cfl3-visc2-cap1.5-surf3"  # tisph/model/numerics.py STEP_FACTOR_DEFAULT, chosen from this front
PLAN = {  # the variants each case runs by default: the whole front on the cheapest case, then the candidates
    "shear-3d-clean": ["reference", "cfl2", "cfl3", "cfl3-cap1.5", "cfl3-visc3-cap1.5-surf3", "delta2", "delta3",
                       "f32", "wendland_c2-h1.5"],
    "shear-3d-laden": ["reference", NEW_DEFAULTS, "cfl3-cap1.5"],
    "breakup-3d": ["reference", NEW_DEFAULTS, "cfl3-cap1.5"],
    "shear-2d": ["reference", NEW_DEFAULTS, "cfl3-visc3-cap1.5-surf3"],
}
D_TOLERANCE, PINCH_TOLERANCE = 0.01, 0.5


def arguments(case: str, variant: str, t_end: float | None) -> list:
    preset, dim, res, sets, case_t_end, _ = CASES[case]
    overrides, options = VARIANTS[variant]
    sets = {**sets, **{k: (f"{v:g}" if isinstance(v, float) else str(v)) for k, v in overrides.items()}}
    return ["run", "--preset", preset, "--dim", str(dim), "--res", str(res), "--t-end", f"{t_end or case_t_end:g}",
            *[w for k, v in sets.items() for w in ("--set", f"{k}={v}")], *options, "--no-render", "--quiet"]


def finished(out: Path, args: list) -> dict | None:
    """An earlier run of exactly these arguments in out (its config's command), with its summary."""
    recorded = recorded_run(out)
    if recorded is None:
        return None
    words, summary = recorded
    tail = [*args, "--out", str(out)]
    return summary if words[-len(tail):] == tail else None


def measure(case: str, out: Path, summary: dict) -> dict:
    window = CASES[case][5]
    cols = read_diagnostics(out / "diagnostics.csv")
    t = np.asarray(cols["t"])
    inside = (t >= window[0]) & (t <= window[1])
    row = {"status": summary["status"], "steps": summary["steps"], "wall_s": summary["wall_s"],
           "step_wall_s": summary["step_wall_s"],
           "D": float(np.mean(np.asarray(cols["D"])[inside])),
           "angle_deg": float(np.mean(np.asarray(cols["angle_deg"])[inside]))}
    if "n_droplets" in cols:
        drops = np.asarray(cols["n_droplets"])
        split = np.nonzero(drops >= 2)[0]
        row["pinch_t"] = float(t[split[0]]) if len(split) else None
        row["n_droplets_end"] = int(drops[-1])
    return row


def run(case: str, variant: str, work: Path, threads: int, t_end: float | None) -> dict:
    out = work / f"{case}-{variant}"
    args = arguments(case, variant, t_end)
    summary = finished(out, args)
    if summary is None:
        proc = tisph_process(args + ["--out", str(out)], threads, cwd=ROOT)
        if proc.returncode != 0:
            return {"case": case, "variant": variant, "status": f"failed (exit {proc.returncode})",
                    "message": (proc.stderr.strip().splitlines() or [""])[-1]}
        summary = json.loads((out / "summary.json").read_text())
    return {"case": case, "variant": variant, "command": "python -m tisph " + " ".join(args),
            **measure(case, out, summary)}


def judge(rows: list) -> list:
    """Each row's change against its case's reference row, and whether it is within the tolerances."""
    ref = {r["case"]: r for r in rows if r["variant"] == "reference" and "D" in r}
    for r in rows:
        base = ref.get(r["case"])
        if base is None or "D" not in r:
            continue
        r["D_rel_change"] = r["D"] / base["D"] - 1.0
        r["angle_change_deg"] = r["angle_deg"] - base["angle_deg"]
        r["speedup"] = base["wall_s"] / r["wall_s"]
        r["step_ratio"] = base["steps"] / r["steps"]
        ok = abs(r["D_rel_change"]) <= D_TOLERANCE
        if base.get("pinch_t") is not None:
            ok = ok and r.get("pinch_t") is not None and abs(r["pinch_t"] - base["pinch_t"]) <= PINCH_TOLERANCE
        r["within_tolerance"] = bool(ok)
    return rows


def plot(rows: list, path: Path, threads: int):
    fig, ax = figure(figsize=(7.5, 4.8), dpi=110)
    for case in dict.fromkeys(r["case"] for r in rows):
        pts = [r for r in rows if r["case"] == case and "D_rel_change" in r]
        line, = ax.plot([], [], "o", label=case)
        for r in pts:
            ax.plot(r["wall_s"], 100 * abs(r["D_rel_change"]) + 1e-3, "o", color=line.get_color(),
                    mfc=line.get_color() if r["within_tolerance"] else "none")
            ax.annotate(r["variant"], (r["wall_s"], 100 * abs(r["D_rel_change"]) + 1e-3), fontsize=6)
    ax.axhline(100 * D_TOLERANCE, color="k", ls=":", lw=1)
    ax.set_yscale("log")
    ax.set_xscale("log")
    finish(fig, ax, path, f"wall time (s, {threads} Taichi thread(s) a run)", "|D - D_ref| / D_ref (%)",
           "time-step front: D change against wall time (filled: within 1 %)")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cases", default=",".join(CASES))
    ap.add_argument("--variants", default=None, help="for every case (default: each case's PLAN)")
    ap.add_argument("--t-end", type=float, default=None, help="end time for every case (default: each case's)")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--work", default=str(ROOT / "runs" / "step_front"))
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "step_front"))
    args = ap.parse_args()
    work, rows = Path(args.work), []
    for case in args.cases.split(","):
        for variant in (args.variants.split(",") if args.variants else PLAN[case]):
            rows.append(run(case, variant, work, args.threads, args.t_end))
            print(json.dumps(rows[-1]), flush=True)
    judge(rows)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.with_suffix(".json").write_text(json.dumps({**provenance("python benchmarks/step_front.py"),
                                                    "reference": REFERENCE, "rows": rows}, indent=1) + "\n")
    plot(rows, out.with_suffix(".png"), args.threads)
    print(f"wrote {out}.json and .png")


if __name__ == "__main__":
    main()
