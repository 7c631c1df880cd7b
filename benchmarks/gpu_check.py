"""The GPU check of issue 4: the 3D fig2-surfactant preset with --arch cuda, reported in one JSON.

Runs `python -m tisph run --preset fig2-surfactant --dim 3 --res R --t-end T --set half_y=true --arch cuda`
(the half box: the drop is symmetric about its y mid-plane, so a mirror plane halves the work), then reports
D and the inclination (means over the last third of the run, as benchmarks/paper_cases.py tabulates them),
Gamma_max (particle and kernel-averaged), the surfactant-mass drift, wall and compile time, particle-steps/s
and the backend Taichi actually started. Exits 1 if the backend is not CUDA (Taichi falls back to the CPU
with only a warning), unless --arch says otherwise.

    python benchmarks/gpu_check.py                     # R/dx = 10, T = 10: sized for ~10 min on one GPU
    python benchmarks/gpu_check.py --arch cpu --res 4 --t-end 0.2   # a dry run of the script on the CPU
"""
import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

from paper_cases import load_run, tabulate  # benchmarks/ is on sys.path when this script runs

ROOT = Path(__file__).resolve().parent.parent
BACKENDS = {"cuda": "cuda", "cpu": "x64", "vulkan": "vulkan", "metal": "metal"}


def report(out: Path, wall: float) -> dict:
    """paper_cases' row for the run (window: its last third), with the backend and the process wall time."""
    run = load_run(out)
    t_end = run["columns"]["t"][-1]
    row = tabulate(run, (2 * t_end / 3, t_end))
    keys = ("status", "n_fluid", "steps", "t_end", "wall_s", "particle_steps_per_s", "D_mean", "D_sem",
            "angle_deg_mean", "gamma_max_peak", "gamma_max_smooth_peak", "surfactant_mass_rel_drift")
    return {"backend": run["summary"]["backend"], "compile_s": run["summary"]["compile_s"], "process_wall_s": wall,
            **{k: row[k] for k in keys}}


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
