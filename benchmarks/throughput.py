"""Throughput of the full Solver.step() against one bare density pass (the unit of cost).

One fresh process per configuration (2D / 3D x f32 / f64), each doing:
  1. warm-up (compiles every kernel), then R interleaved rounds of [K full steps | M bare density passes],
     each block timed with ti.sync(); the medians over rounds give ms/step and ms/pass;
  2. a second process with ti.init(kernel_profiler=True) for the per-kernel (per offloaded task) breakdown.
The bare density pass is written here, not taken from tisph: for every particle, loop over the cells within
one support around it in the solver's own sorted cell grid (cell_start; 5^d cells of half a support, the
cells along a non-periodic last axis as one slot range, as the solver's list build does) and sum W over
candidates inside the support, with the minimum image on periodic axes; no neighbour lists, no mirror
images, no kinds. It is the cheapest density the solver's data structure allows: the unit of cost.

    python benchmarks/throughput.py [--quick] [--arch cpu|cuda] [--out DIR]

Writes DIR/throughput.json and DIR/throughput.png (default DIR = benchmarks/results).
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

# The same shear box and particle layout for every step variant (2D 200 x 100 = 20 000 fluid particles,
# 3D 64 x 32 x 32 = 65 536): "core" = the couette scene in the 8R x 4R (x 4R) box (no interface terms);
# "surface_tension" = the clean shear drop; "surfactant" = the shear drop with Gamma0 = 1 (paper Fig. 2).
TERMS = {
    "core": ("couette", {"Lx": 8.0, "Ly": 4.0, "Lz": 4.0}),
    "surface_tension": ("shear_drop", {}),
    "surfactant": ("shear_drop", {"gamma0": 1.0}),
}
CONFIGS = [
    {"dim": d, "precision": prec, "terms": terms, "res": 25 if d == 2 else 8}
    for d in (2, 3) for prec in ("f32", "f64") for terms in TERMS
    if prec == "f64" or terms != "surfactant"  # surfactant mass conservation needs f64
]
TARGET_RATIO, TARGET_2D = 3.0, 1.0e6
PYSPH_2D = 535_000  # plain WCSPH 2D at 22 500 particles


def build_solver(cfg, arch, profiler=False):
    from tisph.numerics import derive
    from tisph.scenes import SCENES
    from tisph.solver import Solver, init_taichi

    init_taichi(arch, cfg["precision"], **({"kernel_profiler": True} if profiler else {}))
    scene_name, overrides = TERMS[cfg["terms"]]
    scene = SCENES[scene_name]
    values = scene.resolve(overrides)
    setup = scene.build(values, cfg["dim"], cfg["res"])
    numerics = derive(setup, values["dt_factor"], values["density_variation"])
    return Solver(setup, numerics, values["density_error_bound"]), setup


def bare_density(sim):
    """A minimal density kernel over the solver's sorted cell grid (see the module docstring)."""
    import taichi as ti

    from tisph.neighbors import CELLS_PER_SUPPORT

    g, kern = sim.grid, sim.kernel
    dim, n = sim.dim, sim.n
    origin, size, ncell = list(g.origin), list(g.cell_size), list(g.ncell)
    periodic, length = g.periodic, list(g.length)
    h2 = g.support * g.support
    x, cell_start = sim.x, g.cell_start
    sigma = ti.field(sim.real, n)
    reach = CELLS_PER_SUPPORT
    merged = not periodic[dim - 1]  # cells along a non-periodic last axis are adjacent slots: one range
    lead = dim - 1 if merged else dim

    @ti.kernel
    def density_pass():
        for i in range(n):
            xi = x[i]
            base = ti.Vector([0] * dim)
            for a in ti.static(range(dim)):
                base[a] = ti.cast(ti.floor((xi[a] - origin[a]) / size[a]), ti.i32)
            s = 0.0
            for off in ti.grouped(ti.ndrange(*([(-reach, reach + 1)] * lead))):
                c = ti.Vector([0] * dim)
                ok = True
                for a in ti.static(range(lead)):
                    c[a] = base[a] + off[a]
                    if ti.static(periodic[a]):
                        c[a] = c[a] % ncell[a]
                    elif c[a] < 0 or c[a] >= ncell[a]:
                        ok = False
                if ok:
                    first, stop = 0, 0
                    if ti.static(merged):
                        c[dim - 1] = ti.max(base[dim - 1] - reach, 0)
                        lin = 0
                        for a in ti.static(range(dim)):
                            lin = lin * ncell[a] + c[a]
                        first = cell_start[lin]
                        stop = cell_start[lin + ti.min(base[dim - 1] + reach, ncell[dim - 1] - 1) - c[dim - 1] + 1]
                    else:
                        lin = 0
                        for a in ti.static(range(dim)):
                            lin = lin * ncell[a] + c[a]
                        first, stop = cell_start[lin], cell_start[lin + 1]
                    for j in range(first, stop):
                        r = xi - x[j]
                        for a in ti.static(range(dim)):
                            if ti.static(periodic[a]):
                                if r[a] > 0.5 * length[a]:
                                    r[a] -= length[a]
                                elif r[a] < -0.5 * length[a]:
                                    r[a] += length[a]
                        d2 = r.norm_sqr()
                        if d2 < h2:
                            s += kern.w(ti.sqrt(d2))
            sigma[i] = s

    return density_pass, sigma


def measure(cfg, arch, quick):
    """Interleaved rounds of full steps and bare density passes in this process."""
    import numpy as np
    import taichi as ti

    t0 = time.perf_counter()
    sim, setup = build_solver(cfg, arch)
    density_pass, sigma = bare_density(sim)
    for _ in range(3):  # compile and settle
        sim.step()
        density_pass()
    ti.sync()
    compile_s = time.perf_counter() - t0
    # sanity: interior sum of W over all neighbours ~ 1/dx^d (within a few percent on a lattice)
    s_np = sigma.to_numpy()
    unit = float(np.median(s_np) * setup.dx**setup.dim)
    rounds, k_steps, m_pass = (5, 3, 3) if quick else (15, 5, 5)
    if cfg["dim"] == 3:
        rounds, k_steps, m_pass = (5, 2, 2) if quick else (11, 3, 3)
    step_ms, pass_ms = [], []
    for _ in range(rounds):
        ti.sync()
        a = time.perf_counter()
        for _ in range(k_steps):
            sim.step()
        ti.sync()
        b = time.perf_counter()
        for _ in range(m_pass):
            density_pass()
        ti.sync()
        c = time.perf_counter()
        step_ms.append((b - a) / k_steps * 1e3)
        pass_ms.append((c - b) / m_pass * 1e3)
    step, dpass = statistics.median(step_ms), statistics.median(pass_ms)
    # per round the step and the pass run back to back, so their ratio sees the same machine load;
    # the fastest round is the best estimate of an unloaded machine
    ratios = [a / b for a, b in zip(step_ms, pass_ms)]
    return {
        **cfg, "arch": arch, "n_fluid": setup.n_fluid, "n_wall": setup.n_wall, "n_total": sim.n,
        "neighbour_capacity": sim.grid.capacity, "max_neighbours": int(sim.grid.max_count[None]),
        "rounds": rounds, "steps_per_round": k_steps, "passes_per_round": m_pass,
        "ms_per_step": step, "ms_per_density_pass": dpass, "ratio_step_to_density_pass": step / dpass,
        "particle_steps_per_s": setup.n_fluid / (step * 1e-3),
        "ratio_median_of_rounds": statistics.median(ratios),
        "ms_per_step_min": min(step_ms), "ms_per_density_pass_min": min(pass_ms),
        "particle_steps_per_s_best_round": setup.n_fluid / (min(step_ms) * 1e-3),
        "ms_per_step_rounds": step_ms, "ms_per_density_pass_rounds": pass_ms,
        "steps_done": sim.steps, "sim_time": sim.t, "density_error": float(sim.stats[None].density_error),
        "bare_density_sum_w_dx_d": unit, "compile_and_warmup_s": compile_s,
    }


def profile(cfg, arch, quick):
    """Per-task kernel times (ti.profiler) over a few steps and bare density passes."""
    import taichi as ti
    from taichi.profiler.kernel_profiler import get_default_kernel_profiler

    sim, setup = build_solver(cfg, arch, profiler=True)
    density_pass, _ = bare_density(sim)
    for _ in range(3):
        sim.step()
        density_pass()
    ti.sync()
    ti.profiler.clear_kernel_profiler_info()
    steps = 3 if quick else 8
    for _ in range(steps):
        sim.step()
    for _ in range(steps):
        density_pass()
    ti.sync()
    prof = get_default_kernel_profiler()
    prof._update_records()
    prof._count_statistics()
    rows = []
    for name, r in prof._statistical_results.items():
        rows.append({"task": name, "calls_per_step": r.counter / steps, "ms_per_step": r.total_time / steps,
                     "ms_min": r.min_time, "ms_max": r.max_time})
    rows.sort(key=lambda r: -r["ms_per_step"])
    dens = sum(r["ms_per_step"] for r in rows if "density_pass" in r["task"])
    step_tasks = [r for r in rows if "density_pass" not in r["task"]]
    for r in step_tasks:
        r["density_passes"] = r["ms_per_step"] / dens if dens else None
    return {"steps": steps, "bare_density_pass_ms": dens, "kernel_ms_per_step": sum(r["ms_per_step"] for r in step_tasks),
            "tasks": step_tasks, "stages": group_stages(step_tasks, dens)}


STAGES = [  # (stage, substrings of Taichi task names)
    ("kick+drift", ("_kick_drift",)),
    ("sort: bin+count", ("_bin",)),
    ("sort: permute", ("_permute",)),
    ("neighbour lists", ("_build",)),
    ("density+EOS", ("density",)),
    ("walls", ("walls",)),
    ("forces", ("forces",)),
    ("kick", ("_kick",)),
]


def group_stages(tasks, dens):
    out = {}
    for r in tasks:
        stage = next((s for s, keys in STAGES if any(k in r["task"] for k in keys)), "other")
        out[stage] = out.get(stage, 0.0) + r["ms_per_step"]
    return {k: {"ms_per_step": v, "density_passes": v / dens if dens else None} for k, v in out.items()}


def worker(args):
    cfg = json.loads(args.worker)
    result = profile(cfg, args.arch, args.quick) if args.profile else measure(cfg, args.arch, args.quick)
    print("RESULT " + json.dumps(result))


def run_child(cfg, arch, quick, prof):
    cmd = [sys.executable, __file__, "--worker", json.dumps(cfg), "--arch", arch] + (["--quick"] if quick else [])
    cmd += ["--profile"] if prof else []
    env = dict(os.environ, TI_SKIP_VERSION_CHECK="ON")
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=ROOT)
    for line in proc.stdout.splitlines():
        if line.startswith("RESULT "):
            return json.loads(line[7:])
    raise RuntimeError(f"benchmark child failed ({proc.returncode}):\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}")


def chart(results, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    labels = [f"{r['dim']}D {r['precision']} {r['terms'].replace('_', ' ')}" for r in results]
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(14, 4.5))
    a1.bar(labels, [r["particle_steps_per_s"] / 1e6 for r in results], color="tab:blue")
    a1.axhline(TARGET_2D / 1e6, ls="--", c="k", lw=1, label="2D target 1 M")
    a1.axhline(PYSPH_2D / 1e6, ls=":", c="tab:red", lw=1, label="PySPH 2D 0.535 M")
    a1.set_ylabel("million particle-steps / s")
    a1.set_title("full Solver.step() throughput")
    a1.legend(fontsize=8)
    # stacked per-stage breakdown in density passes
    stages = [s for s, _ in STAGES] + ["other"]
    bottom = [0.0] * len(results)
    cmap = plt.get_cmap("tab10")
    for k, st in enumerate(stages):
        vals = [r.get("profile", {}).get("stages", {}).get(st, {}).get("density_passes") or 0.0 for r in results]
        if any(vals):
            a2.bar(labels, vals, bottom=bottom, label=st, color=cmap(k % 10))
            bottom = [b + v for b, v in zip(bottom, vals)]
    a2.scatter(labels, [r["ratio_step_to_density_pass"] for r in results], c="k", marker="_", s=400, zorder=3,
               label="wall-clock step")
    a2.axhline(TARGET_RATIO, ls="--", c="k", lw=1)
    a2.set_ylabel("cost in bare density passes")
    a2.set_title("step / density pass (kernel profiler stages)")
    a2.legend(fontsize=7, loc="upper left", ncol=2)
    for ax in (a1, a2):
        ax.tick_params(axis="x", labelrotation=60, labelsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


def table(results) -> str:
    lines = ["| case | step | fluid particles | particle-steps/s (median / best round) | ms/step | ms/density pass "
             "| step/pass (of medians / median per round) |", "|---|---|---|---|---|---|---|"]
    for r in results:
        lines.append(f"| {r['dim']}D {r['precision']} | {r['terms']} | {r['n_fluid']:,} | {r['particle_steps_per_s'] / 1e6:.2f} M / "
                     f"{r['particle_steps_per_s_best_round'] / 1e6:.2f} M | {r['ms_per_step']:.2f} | "
                     f"{r['ms_per_density_pass']:.2f} | {r['ratio_step_to_density_pass']:.2f} / "
                     f"{r['ratio_median_of_rounds']:.2f} |")
    return "\n".join(lines)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="fewer rounds (a smoke test; sizes unchanged)")
    p.add_argument("--arch", default="cpu", choices=("cpu", "cuda"))
    p.add_argument("--out", default=str(ROOT / "benchmarks" / "results"))
    p.add_argument("--only", default=None, help="e.g. 2d-f64: run one configuration")
    p.add_argument("--no-profile", action="store_true", help="skip the kernel-profiler runs")
    p.add_argument("--worker", default=None, help=argparse.SUPPRESS)
    p.add_argument("--profile", action="store_true", help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.worker:
        return worker(args)
    load_start = os.getloadavg()
    configs = [c for c in CONFIGS if args.only in (None, f"{c['dim']}d-{c['precision']}",
                                                   f"{c['dim']}d-{c['precision']}-{c['terms']}")]
    results = []
    for cfg in configs:
        r = run_child(cfg, args.arch, args.quick, prof=False)
        if not args.no_profile:
            r["profile"] = run_child(cfg, args.arch, args.quick, prof=True)
        results.append(r)
        print(f"{cfg['dim']}D {cfg['precision']} {cfg['terms']}: {r['particle_steps_per_s'] / 1e6:.3f} M particle-steps/s, "
              f"{r['ms_per_step']:.2f} ms/step, density pass {r['ms_per_density_pass']:.2f} ms, "
              f"ratio {r['ratio_step_to_density_pass']:.2f}", flush=True)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, cwd=ROOT).stdout.strip()
    record = {"benchmark": "throughput", "quick": args.quick, "arch": args.arch, "commit": commit,
              "machine": {"cpus": os.cpu_count(), "platform": platform.platform(), "python": platform.python_version(),
                          "loadavg_1_5_15_start": load_start, "loadavg_1_5_15_end": os.getloadavg(),
                          "note": "wall-clock timings; other processes on the same cores inflate ms/step and "
                                  "ms/pass alike, the interleaved ratio much less"},
              "targets": {"ratio_max": TARGET_RATIO, "particle_steps_per_s_2d_min": TARGET_2D,
                          "pysph_2d_reference": PYSPH_2D},
              "results": results}
    (out / "throughput.json").write_text(json.dumps(record, indent=1))
    chart(results, out / "throughput.png")
    print(table(results))
    return 0


if __name__ == "__main__":
    sys.exit(main())
