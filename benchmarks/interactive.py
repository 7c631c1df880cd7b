"""How fast is the live window? Frames per second and simulated time per wall second of `run --gui`.

For each resolution the 2D window runs the paper's Fig. 2 surfactant drop (the preset fig2-surfactant: 8R x 4R
box, Gamma0 = 1, Pe_s = 10) for a fixed number of frames under a virtual display (xvfb-run, unless DISPLAY is
set), with the Session's own pacing (steps per frame chosen to hold 30 frames/s); the numbers are the window's
statistics in summary.json (from the first frame on, so compiling is not counted; frames shown, and those
dropped while the window, drawing in its own process, was busy with the last one). Beside each, the same case
without a window for as many steps as the window's run made (a step costs more as the drop deforms: at R/dx 10,
2.9 ms over the first 600 steps, 3.6 ms over the first 3 300, one thread): steps/s and time units/s of the bare
solver, the most a window could show; and in this process the cost of a
step of the fused solver (one kernel launch a step, the default) against the staged one (a launch per stage,
Solver(fused=False)), the per-step overhead at small N. Targets
(issue: teaching window): >= 30 frames/s with >= 0.5 time units/s at R/dx = 10 on 2 cores.
Each resolution starts once the 1-minute load average is below 1 (at most 3 minutes' wait), so the last one's
threads do not weigh on it. Writes benchmarks/results/interactive.json (with the commit, the load average
before each run) and .png.

    python benchmarks/interactive.py [--res 8,10,15] [--frames 300] [--steps 600]
"""
import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from _common import figure, finish  # noqa: E402
from tisph.studies.jobs import provenance  # noqa: E402

CASE = ["--preset", "fig2-surfactant", "--t-end", "1000", "--quiet", "--no-render"]
TARGET_FPS, TARGET_RATE, TARGET_RES = 30.0, 0.5, 10


def tisph(args, display: bool) -> dict:
    """Run `python -m tisph run ARGS` (under xvfb-run when a display is wanted and none is set); its summary."""
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [sys.executable, "-m", "tisph", "run", *args, "--out", tmp]
        if display and not os.environ.get("DISPLAY"):
            if shutil.which("xvfb-run") is None:
                sys.exit("benchmarks/interactive.py: needs a display or xvfb-run (apt-get install xvfb)")
            cmd = ["xvfb-run", "-a", "-s", "-screen 0 1280x1024x24", *cmd]
        env = dict(os.environ, TI_SKIP_VERSION_CHECK="ON", MPLBACKEND="Agg")
        proc = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True)
        if proc.returncode != 0:
            sys.exit(f"{' '.join(cmd)} failed:\n{proc.stderr[-2000:]}")
        return json.loads((Path(tmp) / "summary.json").read_text())


def step_costs(res: float, steps: int) -> dict:
    """ms per step of the staged and the fused solver on the same case (10 warm-up steps each, then `steps`)."""
    import time

    from tisph.app.run import RunRequest, prepare
    from tisph.sph.solver import Solver, init_taichi

    prep = prepare(RunRequest(preset="fig2-surfactant", res=res, out="unused"))
    costs = {}
    for fused in (False, True):
        init_taichi("cpu", "f64")
        sim = Solver(prep.setup, prep.numerics, prep.values["density_error_bound"], prep.values["curvature"],
                     fused=fused)
        for _ in range(10):
            sim.step()
        start = time.perf_counter()
        for _ in range(steps):
            sim.step()
        costs["fused_ms_per_step" if fused else "staged_ms_per_step"] = 1e3 * (time.perf_counter() - start) / steps
    return costs


def settled_load(below: float = 1.0, timeout_s: float = 180.0) -> float:
    """The 1-minute load average once it falls below `below` (the last run's own threads fading out of it),
    or after timeout_s: what it was when the next run starts."""
    import time

    start = time.monotonic()
    while os.getloadavg()[0] >= below and time.monotonic() - start < timeout_s:
        time.sleep(5)
    return os.getloadavg()[0]


def measure(res: float, frames: int, steps: int) -> dict:
    load = settled_load()
    window = tisph([*CASE, "--res", f"{res:g}", "--gui", "--gui-frames", str(frames)], display=True)
    bare = tisph([*CASE, "--res", f"{res:g}", "--max-steps", str(window["steps"])], display=False)
    step_s = bare["n_fluid"] / bare["particle_steps_per_s"]  # the timed steps (compiling excluded)
    dt = bare["t"] / bare["steps"]
    row = {"res": res, "n_fluid": window["n_fluid"], "n_wall": window["n_wall"], "load_before": load,
           **window["window"], "bare_steps_per_s": 1.0 / step_s, "bare_time_units_per_s": dt / step_s,
           "bare_particle_steps_per_s": bare["particle_steps_per_s"], "dt": dt, **step_costs(res, steps)}
    print(f"R/dx {res:g}: {row['frames_per_s']:.1f} frames/s, {row['steps_per_frame']:.1f} steps/frame, "
          f"{row['time_units_per_s']:.3f} time units/s (no window {row['bare_time_units_per_s']:.3f}, "
          f"{row['bare_steps_per_s']:.0f} steps/s), {row['draw_ms']:.1f} ms/frame in the solver's process, "
          f"{row.get('frames_dropped', 0)} frames dropped; a step "
          f"{row['staged_ms_per_step']:.2f} ms staged, {row['fused_ms_per_step']:.2f} ms fused; load {load:.2f}",
          flush=True)
    return row


def plot(rows, path):
    fig, (a1, a2) = figure(ncols=2, figsize=(9, 3.6))
    res = [r["res"] for r in rows]
    a1.plot(res, [r["frames_per_s"] for r in rows], "o-", label="window")
    a1.axhline(TARGET_FPS, color="k", ls="--", lw=0.8, label=f"target {TARGET_FPS:g} at R/dx {TARGET_RES}")
    a1.set_xlabel("R/dx")
    a1.set_ylabel("frames / s")
    a1.grid(True, alpha=0.3)
    a1.legend(fontsize=7)
    a2.plot(res, [r["time_units_per_s"] for r in rows], "o-", label="window")
    a2.plot(res, [r["bare_time_units_per_s"] for r in rows], "s--", label="solver alone (no window, same steps)")
    a2.axhline(TARGET_RATE, color="k", ls="--", lw=0.8, label=f"target {TARGET_RATE:g} at R/dx {TARGET_RES}")
    a2.set_yscale("log")
    finish(fig, a2, path, "R/dx", "simulated time units / wall s",
           "live window, fig2-surfactant 2D (2 cores, Xvfb)")


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--res", default="8,10,15", help="resolutions R/dx (default 8,10,15)")
    p.add_argument("--frames", type=int, default=300, help="frames per window run (default 300)")
    p.add_argument("--steps", type=int, default=600,
                   help="steps of the in-process fused / staged step timing (default 600)")
    p.add_argument("--out", default=str(ROOT / "benchmarks" / "results"), help="folder of interactive.json/png")
    args = p.parse_args(argv)
    rows = [measure(float(r), args.frames, args.steps) for r in args.res.split(",")]
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    record = {**provenance("python benchmarks/interactive.py"), "case": " ".join(CASE), "cpus": os.cpu_count(),
              "targets": {"frames_per_s": TARGET_FPS, "time_units_per_s": TARGET_RATE, "res": TARGET_RES},
              "rows": rows}
    (out / "interactive.json").write_text(json.dumps(record, indent=1) + "\n")
    plot(rows, out / "interactive.png")
    print(f"wrote {out / 'interactive.json'} and .png")


if __name__ == "__main__":
    main()
