"""Throughput of the full Solver.step() against one bare density pass (the unit of cost).

One fresh process per configuration (2D / 3D x f32 / f64), each doing:
  1. warm-up (compiles every kernel), then R interleaved rounds of [K full steps | M bare density passes],
     each block timed with ti.sync(); the medians over rounds give ms/step and ms/pass;
  2. a second process with ti.init(kernel_profiler=True) for the per-kernel (per offloaded task) breakdown,
     with the solver's staged step (a kernel per stage, bitwise the fused step of 1.: tests/test_fused.py).
The bare density pass is written here, not taken from tisph: for every particle, loop over the cells within
one support around it in the solver's own sorted cell grid (cell_start; 7^d cells of a third of a support, the
cells along the last axis as one slot range per period, as the solver's list build does) and sum W over
candidates inside the support, with the minimum image on periodic axes (one shift per scanned column, as
the list build takes it); no neighbour lists, no mirror
images, no kinds. It is the cheapest density the solver's data structure allows: the unit of cost.

Sections (--sections, default all):
  main     2D / 3D x f32 / f64 x {core, surface tension, surfactant}, quintic kernel, all threads;
  kernels  3D f64 clean drop with each kernel (quintic h = dx; Wendland C2 and C4 at h = 1.2 and 1.5 dx);
  scaling  3D f64 core and surfactant steps with TI_CPU_MAX_NUM_THREADS = 1 against 2 (parallel efficiency);
  pysph    3D plain WCSPH on one fully periodic single-phase lattice (65 536 particles): tisph's step, the
           bare density pass and PySPH's WCSPHScheme (benchmarks/pysph_wcsph3d.py, run with the Python of a
           separate PySPH environment: --pysph-python, default $PYSPH_PYTHON or .pysph-venv/bin/python, made
           by `python benchmarks/pysph_env.py`) on the same positions, one after the other in this run; where
           that environment is missing, the section is skipped with one line saying how to get it;
  soluble  2D and 3D f64: the insoluble surfactant step against the soluble one (the same drop with the
           surfactant soluble in the bulk, Pe_b = Pe_s = 10: the same sub-steps), each against its own bare
           density pass, in SOLUBLE_REPEATS alternating pairs of processes; the soluble step's extra cost in
           density passes per pair and their median. Written to DIR/throughput-soluble.json (the other
           sections' throughput.json is left alone when only this section runs).

    python benchmarks/throughput.py [--quick] [--arch cpu|cuda] [--out DIR] [--sections main,kernels,...]

Writes DIR/throughput.json and DIR/throughput.png (default DIR = benchmarks/results). Timings are wall
clock: take them on a quiet machine (the JSON records the load average at start and end).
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
sys.path.insert(0, str(ROOT / "benchmarks"))

from _common import add_pysph_python, pysph_missing, shown  # noqa: E402

# The same shear box and particle layout for every step variant (2D 200 x 100 = 20 000 fluid particles,
# 3D 64 x 32 x 32 = 65 536): "core" = the couette scene in the 8R x 4R (x 4R) box (no interface terms);
# "surface_tension" = the clean shear drop; "surfactant" = the shear drop with Gamma0 = 1 (paper Fig. 2).
TERMS = {
    "core": ("couette", {"Lx": 8.0, "Ly": 4.0, "Lz": 4.0}),
    "surface_tension": ("shear_drop", {}),
    "surfactant": ("shear_drop", {"gamma0": 1.0}),
    "soluble": ("shear_drop", {"gamma0": 1.0, "soluble_in": "bulk", "Pe_b": 10.0}),  # Pe_s 10 (the default)
    "plain_periodic": (None, {}),  # single phase, fully periodic 8 x 4 x 4 box: the PySPH comparison
    "surface_tension_half_y": ("shear_drop", {"half_y": True}),  # the GPU campaign's box (its stage 1 runs --worker)
}
CONFIGS = [
    {"dim": d, "precision": prec, "terms": terms, "res": 25 if d == 2 else 8}
    for d in (2, 3) for prec in ("f32", "f64") for terms in ("core", "surface_tension", "surfactant")
    if prec == "f64" or terms != "surfactant"  # surfactant mass conservation needs f64
]
KERNEL_CONFIGS = [{"dim": 3, "precision": "f64", "terms": "surface_tension", "res": 8, "kernel": k, "h_factor": h}
                  for k, h in (("quintic", 1.0), ("wendland_c2", 1.2), ("wendland_c2", 1.5), ("wendland_c4", 1.2),
                               ("wendland_c4", 1.5))]
SCALING_CONFIGS = [{"dim": 3, "precision": "f64", "terms": t, "res": 8, "threads": n}
                   for t in ("core", "surfactant") for n in (1, 2)]
SCALING_REPEATS = 3  # 1- and 2-thread processes alternate, this many pairs; the speed-up is the median pair's
PYSPH_CONFIG = {"dim": 3, "precision": "f64", "terms": "plain_periodic", "res": 8}
SOLUBLE_CONFIGS = [{"dim": d, "precision": "f64", "terms": t, "res": 25 if d == 2 else 8}
                   for d in (2, 3) for t in ("surfactant", "soluble")]
SOLUBLE_REPEATS = 3  # pairs (insoluble, soluble) per dimension; the machine's speed drifts between processes
SECTIONS = ("main", "kernels", "scaling", "pysph", "soluble")
TARGETS = {"ratio_max": 1.5, "particle_steps_per_s_2d_min": 1.0e6, "clean_3d_f64_min": 0.5e6,
           "surfactant_3d_f64_min": 0.4e6, "thread_scaling_min": 1.8, "fluid_particles_3d_min": 60_000}


def plain_periodic_setup(res, dim=3, h_factor=1.0, kernel="quintic"):
    """One phase (rho0 = 1, eta = 0.1) on the cell-centred lattice of a fully periodic 8 x 4 (x 4) box, at rest
    but for a small Taylor-Green-like velocity field (U = 0.1), so no pair is trivially zero."""
    import numpy as np

    from tisph.model.setup import FLUID, Phase, Setup, lattice

    lengths = np.array([8.0, 4.0, 4.0][:dim])
    lo, hi = -lengths / 2, lengths / 2
    dx = 1.0 / res
    x = lattice(lo, hi, dx)
    k = 2 * np.pi / lengths
    v = np.zeros_like(x)
    v[:, 0] = 0.1 * np.sin(k[0] * x[:, 0]) * np.cos(k[-1] * x[:, -1])
    v[:, -1] = -0.1 * k[0] / k[-1] * np.cos(k[0] * x[:, 0]) * np.sin(k[-1] * x[:, -1])
    return Setup(dim=dim, dx=dx, h_factor=h_factor, box_lo=lo, box_hi=hi, axes=("periodic",) * dim, x=x,
                 phase=np.zeros(len(x), int), kind=np.full(len(x), FLUID), phases=(Phase(1.0, 0.1),), v=v,
                 velocity_scale=0.1, kernel=kernel)


def build_solver(cfg, arch, profiler=False):
    from tisph.model.numerics import derive, derive_from
    from tisph.scenes import SCENES
    from tisph.sph.solver import Solver, init_taichi

    init_taichi(arch, cfg["precision"], **({"kernel_profiler": True} if profiler else {}))
    scene_name, overrides = TERMS[cfg["terms"]]
    overrides = {**overrides, **{k: cfg[k] for k in ("kernel", "h_factor") if k in cfg}}
    if scene_name is None:
        setup = plain_periodic_setup(cfg["res"], cfg["dim"], cfg.get("h_factor", 1.0), cfg.get("kernel", "quintic"))
        return Solver(setup, derive(setup), fused=not profiler), setup
    scene = SCENES[scene_name]
    values = scene.resolve(overrides)
    setup = scene.build(values, cfg["dim"], cfg["res"])
    numerics = derive_from(setup, values)
    return Solver(setup, numerics, values["density_error_bound"], fused=not profiler), setup


def bare_density(sim):
    """A minimal density kernel over the solver's sorted cell grid (see the module docstring)."""
    import taichi as ti

    from tisph.model.grid import CELLS_PER_SUPPORT

    g, kern = sim.grid, sim.kernel
    dim, n = sim.dim, sim.n
    origin, size, ncell = list(g.origin), list(g.cell_size), list(g.ncell)
    periodic, length = g.periodic, list(g.length)
    h2 = g.support * g.support
    x, cell_start = sim.x, g.cell_start
    sigma = ti.field(sim.real, n)
    reach = CELLS_PER_SUPPORT
    last = dim - 1
    wraps = periodic[last]  # a column along a periodic last axis that wraps is two slot ranges

    @ti.kernel
    def density_pass():
        for i in range(n):
            xi = x[i]
            base = ti.Vector([0] * dim)
            for a in ti.static(range(dim)):
                base[a] = ti.cast(ti.floor((xi[a] - origin[a]) / size[a]), ti.i32)
            s = 0.0
            for off in ti.grouped(ti.ndrange(*([(-reach, reach + 1)] * last))):
                c = ti.Vector([0] * dim)
                q = xi  # moved by a period where the column wraps (the minimum image, as the list build does)
                ok = True
                for a in ti.static(range(last)):
                    c[a] = base[a] + off[a]
                    if ti.static(periodic[a]):
                        if c[a] < 0:
                            c[a] += ncell[a]
                            q[a] += length[a]
                        elif c[a] >= ncell[a]:
                            c[a] -= ncell[a]
                            q[a] -= length[a]
                    elif c[a] < 0 or c[a] >= ncell[a]:
                        ok = False
                for period in ti.static((-1, 0, 1) if wraps else (0,)):  # unrolled, as in the list build
                    lo_c = ti.max(base[last] - reach, period * ncell[last])
                    hi_c = ti.min(base[last] + reach, (period + 1) * ncell[last] - 1)
                    if ok and lo_c <= hi_c:
                        c[last] = lo_c - period * ncell[last]
                        lin = 0
                        for a in ti.static(range(dim)):
                            lin = lin * ncell[a] + c[a]
                        first, stop = cell_start[lin], cell_start[lin + hi_c - lo_c + 1]
                        q_p = q
                        if ti.static(wraps):
                            q_p[last] -= period * length[last]
                        for j in range(first, stop):
                            r = q_p - x[j]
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
        **cfg, "arch": arch, "backend": ti.lang.impl.current_cfg().arch.name,
        "n_fluid": setup.n_fluid, "n_wall": setup.n_wall, "n_total": sim.n,
        "neighbour_capacity": sim.grid.capacity, "max_neighbours": int(sim.grid.max_count[None]),
        "rounds": rounds, "steps_per_round": k_steps, "passes_per_round": m_pass,
        "ms_per_step": step, "ms_per_density_pass": dpass, "ratio_step_to_density_pass": step / dpass,
        "particle_steps_per_s": setup.n_fluid / (step * 1e-3),
        "ratio_median_of_rounds": statistics.median(ratios),
        "ms_per_step_min": min(step_ms), "ms_per_density_pass_min": min(pass_ms),
        "particle_steps_per_s_best_round": setup.n_fluid / (min(step_ms) * 1e-3),
        "ms_per_step_rounds": step_ms, "ms_per_density_pass_rounds": pass_ms,
        "steps_done": sim.steps, "sim_time": sim.t, "density_error": float(sim.stats[None].density_error),
        "bare_density_sum_w_dx_d": unit, "compile_and_warmup_s": compile_s, "dt": sim.next_dt(),
        "sound_speed": sim.numerics.c_max, "h": sim.numerics.h, "dx": setup.dx,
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
    return {"steps": steps, "bare_density_pass_ms": dens,
            "kernel_ms_per_step": sum(r["ms_per_step"] for r in step_tasks),
            "tasks": step_tasks, "stages": group_stages(step_tasks, dens)}


STAGES = [  # (stage, substrings of Taichi task names)
    ("kick+drift", ("_kick_drift",)),
    ("sort: bin+count", ("_bin",)),
    ("sort: permute", ("_permute",)),
    ("neighbour lists", ("_build",)),
    ("density+EOS", ("density",)),
    ("walls", ("walls",)),
    ("forces", ("forces",)),
    ("interface", ("colour_gradient", "curvature_and_force")),
    # before surfactant, whose "_update" is in "bulk_update"; the first sub-step's bulk diffusion is in "forces"
    ("soluble", ("bulk_concentration", "coefficients", "substep_rates", "exchange", "bulk_update")),
    ("surfactant", ("hand_over", "concentration", "gradient", "transport", "_limiters", "_limited_rate", "_update")),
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
    if "threads" in cfg:
        env["TI_CPU_MAX_NUM_THREADS"] = str(cfg["threads"])
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=ROOT)
    for line in proc.stdout.splitlines():
        if line.startswith("RESULT "):
            return json.loads(line[7:])
    raise RuntimeError(f"benchmark child failed ({proc.returncode}):\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}")


def runnable_sections(sections: list, pysph_python) -> tuple[list, list]:
    """(the sections to run, a line for each one skipped): pysph needs its peer's environment
    (pysph_missing); every other section runs."""
    problem = pysph_missing(pysph_python) if "pysph" in sections else None
    if problem is None:
        return list(sections), []
    return [s for s in sections if s != "pysph"], [f"throughput: skipping section pysph: {problem}"]


def pysph_command(python, threads: int, quick: bool, positions: Path, out: Path) -> list:
    """The PySPH run of run_pysph, run from the repository root: paths inside it relative to it, so that the
    command a result records is the same on every clone."""
    return [shown(python), "benchmarks/pysph_wcsph3d.py", "--positions", shown(positions),
            "--steps", "10" if quick else "30", "--openmp", "--threads", str(threads), "--n-layers", "1",
            "--out", shown(out)]


def run_pysph(cfg, tisph_result, python, quick, work: Path) -> dict:
    """PySPH's WCSPHScheme on the positions tisph ran (same lattice, velocities, h, sound speed; dt = 0.25 h/c0,
    tisph's CFL limit at rest), in PySPH's own environment, with OpenMP on two threads and on one. Ghost
    layers one support deep (--n-layers 1, the least that is correct: PySPH's default 2 only adds work). Each
    run's record keeps the command as run (pysph_command), not the interpreter's absolute path."""
    import shlex

    import numpy as np

    setup = plain_periodic_setup(cfg["res"], cfg["dim"])
    positions = work / "pysph_positions.npz"
    np.savez(positions, x=setup.x, v=setup.v, dx=setup.dx, h=tisph_result["h"], box_lo=setup.box_lo,
             box_hi=setup.box_hi, rho0=1.0, c0=tisph_result["sound_speed"])
    rows = []
    for threads in (2, 1):
        out = work / f"pysph_{threads}.json"
        cmd = pysph_command(python, threads, quick, positions, out)
        proc = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT)
        if proc.returncode != 0:
            raise RuntimeError(f"PySPH run failed ({proc.returncode}):\n{proc.stdout[-2000:]}\n{proc.stderr[-2000:]}")
        rows.append(json.loads(out.read_text()) | {"omp_threads": threads, "command": shlex.join(cmd)})
        out.unlink()
    return {"runs": rows, "n": len(setup.x)}


def label(r) -> str:
    text = f"{r['dim']}D {r['precision']} {r['terms'].replace('_', ' ')}"
    if "kernel" in r:
        text += f" {r['kernel']} h={r['h_factor']:g}dx"
    if "threads" in r:
        text += f" {r['threads']} thread{'s' if r['threads'] > 1 else ''}"
    return text


def chart(record, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    results = record["main"] + record.get("kernels", [])
    labels = [label(r) for r in results]
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(15, 5))
    a1.bar(labels, [r["particle_steps_per_s"] / 1e6 for r in results], color="tab:blue")
    for key, text, style in (("particle_steps_per_s_2d_min", "2D target", "--"),
                             ("clean_3d_f64_min", "3D clean target", ":"),
                             ("surfactant_3d_f64_min", "3D surfactant target", "-.")):
        a1.axhline(TARGETS[key] / 1e6, ls=style, c="k", lw=1, label=f"{text} {TARGETS[key] / 1e6:g} M")
    pysph = record.get("pysph")
    if pysph:
        best = max(run["particle_steps_per_s"] for run in pysph["pysph"]["runs"])
        a1.axhline(best / 1e6, ls=":", c="tab:red", lw=1.5, label=f"PySPH WCSPH 3D {best / 1e6:.3f} M (same run)")
    a1.set_ylabel("million particle-steps / s")
    a1.set_yscale("log")
    a1.set_title("full Solver.step() throughput")
    a1.legend(fontsize=7)
    stages = [st for st, _ in STAGES] + ["other"]
    bottom = [0.0] * len(results)
    cmap = plt.get_cmap("tab10")
    for k, st in enumerate(stages):
        vals = [r.get("profile", {}).get("stages", {}).get(st, {}).get("density_passes") or 0.0 for r in results]
        if any(vals):
            a2.bar(labels, vals, bottom=bottom, label=st, color=cmap(k % 10))
            bottom = [b + v for b, v in zip(bottom, vals)]
    a2.scatter(labels, [r["ratio_step_to_density_pass"] for r in results], c="k", marker="_", s=400, zorder=3,
               label="wall-clock step")
    a2.axhline(TARGETS["ratio_max"], ls="--", c="k", lw=1, label="target")
    a2.set_ylabel("cost in bare density passes")
    a2.set_title("step / density pass (kernel profiler stages)")
    a2.legend(fontsize=7, loc="upper left", ncol=2)
    for ax in (a1, a2):
        ax.tick_params(axis="x", labelrotation=70, labelsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


def table(results) -> str:
    lines = ["| case | fluid particles | neighbours (max) | particle-steps/s (median / best round) | ms/step | "
             "ms/density pass | step/pass (of medians / median per round) |", "|---|---|---|---|---|---|---|"]
    for r in results:
        lines.append(f"| {label(r)} | {r['n_fluid']:,} | {r['max_neighbours']} | "
                     f"{r['particle_steps_per_s'] / 1e6:.3f} M / "
                     f"{r['particle_steps_per_s_best_round'] / 1e6:.3f} M | {r['ms_per_step']:.2f} | "
                     f"{r['ms_per_density_pass']:.2f} | {r['ratio_step_to_density_pass']:.2f} / "
                     f"{r['ratio_median_of_rounds']:.2f} |")
    return "\n".join(lines)


def scaling_table(rows) -> tuple[str, list]:
    """Per step variant: the speed-up of each alternating (1 thread, 2 threads) pair of processes; the median."""
    out = []
    lines = ["| step | ms/step, 1 thread | ms/step, 2 threads | speed-up (median of pairs; each pair) | bare pass |",
             "|---|---|---|---|---|"]
    for terms in dict.fromkeys(r["terms"] for r in rows):
        ones = [r for r in rows if r["terms"] == terms and r["threads"] == 1]
        twos = [r for r in rows if r["terms"] == terms and r["threads"] == 2]
        pairs = [a["ms_per_step"] / b["ms_per_step"] for a, b in zip(ones, twos)]
        passes = [a["ms_per_density_pass"] / b["ms_per_density_pass"] for a, b in zip(ones, twos)]
        ms1 = statistics.median(r["ms_per_step"] for r in ones)
        ms2 = statistics.median(r["ms_per_step"] for r in twos)
        out.append({"terms": terms, "n_fluid": ones[0]["n_fluid"], "ms_1": ms1, "ms_2": ms2, "pair_speedups": pairs,
                    "speedup": statistics.median(pairs), "density_pass_speedup": statistics.median(passes)})
        lines.append(f"| 3D f64 {terms} ({ones[0]['n_fluid']:,} fluid) | {ms1:.1f} | {ms2:.1f} | "
                     f"{out[-1]['speedup']:.2f}x ({', '.join(f'{p:.2f}' for p in pairs)}) | "
                     f"{out[-1]['density_pass_speedup']:.2f}x |")
    return "\n".join(lines), out


def soluble_rows(rows) -> list:
    """Per dimension: the soluble step's cost over the insoluble one in bare density passes (each step against
    its own process's pass), for each (insoluble, soluble) pair of runs in order, and the median."""
    out = []
    for dim in dict.fromkeys(r["dim"] for r in rows):
        base, sol = ([r for r in rows if r["dim"] == dim and r["terms"] == t] for t in ("surfactant", "soluble"))
        extra = [b["ratio_step_to_density_pass"] - a["ratio_step_to_density_pass"] for a, b in zip(base, sol)]
        out.append({"dim": dim, "n_fluid": sol[0]["n_fluid"],
                    "ms_surfactant": statistics.median(r["ms_per_step"] for r in base),
                    "ms_soluble": statistics.median(r["ms_per_step"] for r in sol),
                    "ratio_surfactant": statistics.median(r["ratio_step_to_density_pass"] for r in base),
                    "ratio_soluble": statistics.median(r["ratio_step_to_density_pass"] for r in sol),
                    "extra_density_passes_pairs": extra, "extra_density_passes": statistics.median(extra)})
    return out


def soluble_table(rows) -> str:
    lines = ["| case | fluid particles | ms/step insoluble / soluble (medians) | step/pass insoluble / soluble "
             "(medians) | extra density passes: median (each pair) |", "|---|---|---|---|---|"]
    for r in rows:
        pairs = ", ".join(f"{x:.2f}" for x in r["extra_density_passes_pairs"])
        lines.append(f"| {r['dim']}D f64 surfactant | {r['n_fluid']:,} | {r['ms_surfactant']:.2f} / "
                     f"{r['ms_soluble']:.2f} | {r['ratio_surfactant']:.2f} / {r['ratio_soluble']:.2f} | "
                     f"{r['extra_density_passes']:.2f} ({pairs}) |")
    return "\n".join(lines)


def pysph_table(section) -> str:
    t = section["tisph"]
    lines = ["| code | particles | particle-steps/s | ms/step |", "|---|---|---|---|",
             f"| tisph step (f64, quintic, all threads) | {t['n_fluid']:,} | {t['particle_steps_per_s'] / 1e6:.3f} M | "
             f"{t['ms_per_step']:.1f} |",
             f"| bare density pass | {t['n_fluid']:,} | {t['n_fluid'] / t['ms_per_density_pass'] * 1e-3:.3f} M | "
             f"{t['ms_per_density_pass']:.1f} |"]
    for run in section["pysph"]["runs"]:
        lines.append(f"| PySPH {run.get('pysph_version', '?')} WCSPHScheme, OpenMP {run['omp_threads']} thread(s) | "
                     f"{run['n_particles']:,} | {run['particle_steps_per_s'] / 1e6:.3f} M | "
                     f"{1e3 * run['seconds_per_step']:.1f} |")
    return "\n".join(lines)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="fewer rounds (a smoke test; sizes unchanged)")
    p.add_argument("--arch", default="cpu", choices=("cpu", "cuda", "vulkan", "metal"))
    p.add_argument("--out", default=str(ROOT / "benchmarks" / "results"))
    p.add_argument("--sections", default=",".join(SECTIONS), help=f"comma-separated subset of {', '.join(SECTIONS)}")
    p.add_argument("--only", default=None, help="main section: e.g. 2d-f64 or 3d-f64-surfactant")
    p.add_argument("--no-profile", action="store_true", help="skip the kernel-profiler runs")
    add_pysph_python(p)
    p.add_argument("--worker", default=None, help=argparse.SUPPRESS)
    p.add_argument("--profile", action="store_true", help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.worker:
        return worker(args)
    sections = args.sections.split(",")
    if set(sections) - set(SECTIONS):
        p.error(f"--sections: allowed {', '.join(SECTIONS)}")
    sections, skipped = runnable_sections(sections, args.pysph_python)
    for line in skipped:
        print(line, file=sys.stderr, flush=True)
    if not sections:
        return 1  # nothing left to measure
    load_start = os.getloadavg()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    from tisph.studies.jobs import git_commit

    record = {"benchmark": "throughput", "quick": args.quick, "arch": args.arch, "commit": git_commit(), "main": []}

    def timed(cfg, prof=not args.no_profile):
        r = run_child(cfg, args.arch, args.quick, prof=False)
        if prof:
            r["profile"] = run_child(cfg, args.arch, args.quick, prof=True)
        print(f"{label(cfg)}: {r['particle_steps_per_s'] / 1e6:.3f} M particle-steps/s, "
              f"{r['ms_per_step']:.2f} ms/step, density pass {r['ms_per_density_pass']:.2f} ms, "
              f"ratio {r['ratio_step_to_density_pass']:.2f}", flush=True)
        return r

    if "main" in sections:
        record["main"] = [timed(c) for c in CONFIGS if args.only in (None, f"{c['dim']}d-{c['precision']}",
                                                                      f"{c['dim']}d-{c['precision']}-{c['terms']}")]
    if "kernels" in sections:
        record["kernels"] = [timed(c) for c in KERNEL_CONFIGS]
    if "scaling" in sections:
        rows = [timed(c, prof=False) for _ in range(SCALING_REPEATS) for c in SCALING_CONFIGS]
        record["scaling"] = {"runs": rows, "table": scaling_table(rows)[1]}
    if "pysph" in sections:
        t = timed(PYSPH_CONFIG, prof=False)
        record["pysph"] = {"tisph": t, "pysph": run_pysph(PYSPH_CONFIG, t, args.pysph_python, args.quick, out)}
        (out / "pysph_positions.npz").unlink()
    if "soluble" in sections:
        rows = [timed(c, prof=False) for _ in range(SOLUBLE_REPEATS) for c in SOLUBLE_CONFIGS]
        soluble = {"benchmark": "throughput-soluble", "quick": args.quick, "arch": args.arch,
                   "commit": record["commit"], "runs": rows, "table": soluble_rows(rows),
                   "loadavg_1_5_15_start": load_start, "loadavg_1_5_15_end": os.getloadavg(),
                   "target_extra_density_passes_max": 1.0}
        (out / "throughput-soluble.json").write_text(json.dumps(soluble, indent=1))
        print(soluble_table(soluble["table"]))
        if sections == ["soluble"]:
            return 0
    record["machine"] = {"cpus": os.cpu_count(), "platform": platform.platform(), "python": platform.python_version(),
                         "loadavg_1_5_15_start": load_start, "loadavg_1_5_15_end": os.getloadavg(),
                         "note": "wall-clock timings; other processes on the same cores inflate ms/step and "
                                 "ms/pass alike, the interleaved ratio much less"}
    record["targets"] = TARGETS
    (out / "throughput.json").write_text(json.dumps(record, indent=1))
    if record["main"]:
        chart(record, out / "throughput.png")
    print(table(record["main"] + record.get("kernels", [])))
    if "scaling" in record:
        print(scaling_table(record["scaling"]["runs"])[0])
    if "pysph" in record:
        print(pysph_table(record["pysph"]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
