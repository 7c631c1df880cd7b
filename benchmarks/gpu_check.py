"""The GPU check of issue 4: the 3D fig2-surfactant preset with --arch cuda, reported in one JSON.

Runs `python -m tisph run --preset fig2-surfactant --dim 3 --res R --t-end T --set half_y=true --arch cuda`
(the half box: the drop is symmetric about its y mid-plane, so a mirror plane halves the work), then reports
D and the inclination (means over the last third of the run), Gamma_max (particle and kernel-averaged), the
surfactant-mass drift, wall and compile time, particle-steps/s and the backend Taichi actually started. Exits
1 if the backend is not CUDA (Taichi falls back to the CPU with only a warning), unless --arch says otherwise.

    python benchmarks/gpu_check.py                     # R/dx = 10, T = 10: sized for ~10 min on one GPU
    python benchmarks/gpu_check.py --arch cpu --res 4 --t-end 0.2   # a dry run of the script on the CPU
"""
import argparse
import csv
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
BACKENDS = {"cuda": "cuda", "cpu": "x64", "vulkan": "vulkan", "metal": "metal"}


def report(out: Path, wall: float) -> dict:
    summary = json.loads((out / "summary.json").read_text())
    rows = list(csv.DictReader(open(out / "diagnostics.csv")))
    col = {k: np.array([float(r[k]) for r in rows]) for k in ("t", "D", "angle_deg", "gamma_max",
                                                              "gamma_max_smooth", "surfactant_mass")}
    late = col["t"] >= 2 * col["t"][-1] / 3
    keys = ("status", "backend", "n_fluid", "steps", "t", "wall_s", "compile_s", "particle_steps_per_s")
    return {**{k: summary.get(k) for k in keys}, "process_wall_s": wall,
            "D_late_mean": float(col["D"][late].mean()), "D_final": float(col["D"][-1]),
            "angle_deg_late_mean": float(col["angle_deg"][late].mean()),
            "gamma_max_peak": float(col["gamma_max"].max()), "gamma_max_smooth_peak": float(col["gamma_max_smooth"].max()),
            "surfactant_mass_rel_drift": float(np.abs(col["surfactant_mass"] / col["surfactant_mass"][0] - 1).max())}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--arch", default="cuda", choices=sorted(BACKENDS))
    ap.add_argument("--res", type=int, default=10)
    ap.add_argument("--t-end", type=float, default=10.0)
    ap.add_argument("--precision", default="f64", choices=("f32", "f64"))
    ap.add_argument("--out", default=str(ROOT / "runs" / "gpu_check"))
    ap.add_argument("--results", default=str(ROOT / "benchmarks" / "results" / "gpu_check.json"))
    args = ap.parse_args()
    cmd = [sys.executable, "-m", "tisph", "run", "--preset", "fig2-surfactant", "--dim", "3", "--res", str(args.res),
           "--t-end", str(args.t_end), "--set", "half_y=true", "--arch", args.arch, "--precision", args.precision,
           "--out", args.out, "--no-render", "--quiet"]
    print(" ".join(cmd[1:]), flush=True)
    start = time.perf_counter()
    proc = subprocess.run(cmd, cwd=ROOT, env=dict(os.environ, TI_SKIP_VERSION_CHECK="ON"))
    wall = time.perf_counter() - start
    if not (Path(args.out) / "summary.json").exists():
        sys.exit(f"gpu_check: the run wrote no summary (exit {proc.returncode})")
    result = {"command": " ".join(cmd[1:]), "arch": args.arch, **report(Path(args.out), wall)}
    Path(args.results).parent.mkdir(parents=True, exist_ok=True)
    Path(args.results).write_text(json.dumps(result, indent=2) + "\n")
    print(json.dumps(result, indent=2))
    if result["backend"] != BACKENDS[args.arch]:
        sys.exit(f"gpu_check: asked for {args.arch} but Taichi ran on {result['backend']}")
    if result["status"] != "ok":
        sys.exit(f"gpu_check: run status {result['status']}")


if __name__ == "__main__":
    main()
