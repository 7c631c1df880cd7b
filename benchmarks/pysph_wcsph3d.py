"""PySPH's plain WCSPH in 3D, timed on a given fully periodic particle set (for a side-by-side throughput figure).

Run it with the python of a virtual environment that has PySPH (it does not import tisph), e.g.

    .pysph-venv/bin/python benchmarks/pysph_wcsph3d.py --positions lattice.npz --steps 20 \
        --out result.json [--openmp [--threads 2]]

The npz holds: x (N, 3) float64 fluid positions (a cubic lattice filling a fully periodic box), dx, h,
box_lo (3,), box_hi (3,), rho0, c0; optionally v (N, 3) initial velocities (zero when absent).

What runs is PySPH's own Application machinery: pysph.sph.scheme.WCSPHScheme on one fluid array, with a
DomainManager periodic on x, y and z, the QuinticSpline kernel (dim=3, support 3h) at the given h, the
scheme's PEC integrator with WCSPHStep (one force evaluation per step), a fixed dt (default 0.25 h / c0),
no file output (--disable-output; the run's log and info file go to a temporary folder that is removed).
The scheme's equations are TaitEOS (gamma 7) | ContinuityEquation + MomentumEquation (artificial
viscosity alpha, default 0.1, beta 0) + XSPHCorrection; XSPH is switched off the way PySPH documents it
(eps = 0, the default here) but its term stays in the loop, so the pair loop costs the same.

PySPH compiles the generated Cython code inside Application.setup(); the solver's first steps (first
neighbour search on warm caches, page faults) are excluded as well: the solver runs --warmup + --steps
steps in one Solver.solve() call and a post-step callback stamps the wall clock after every step, so the
figure is the wall time of the last --steps steps.

Writes --out (JSON): pysph version, particles, steps, seconds, particle_steps_per_s, openmp and threads,
scheme / equations / integrator, kernel, h/dx, neighbours per particle (from PySPH's NNPS, self included),
ghost particles of the periodic domain, load average, the command line.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import sys
import tempfile
import time


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--positions", required=True, help="npz with x, dx, h, box_lo, box_hi, rho0, c0 [, v]")
    p.add_argument("--steps", type=int, default=20, help="timed steps (default 20)")
    p.add_argument("--warmup", type=int, default=3, help="untimed steps before them (default 3)")
    p.add_argument("--out", default=None, help="JSON result file (default: print only)")
    p.add_argument("--openmp", action="store_true", help="compile and run with OpenMP")
    p.add_argument("--threads", type=int, default=None,
                   help="OpenMP threads (default: OMP_NUM_THREADS, else all cores)")
    p.add_argument("--dt-factor", type=float, default=0.25, help="dt = factor * h / c0 (default 0.25)")
    p.add_argument("--alpha", type=float, default=0.1,
                   help="artificial viscosity alpha of MomentumEquation (WCSPHScheme default 0.1)")
    p.add_argument("--xsph-eps", type=float, default=0.0,
                   help="XSPHCorrection eps (0 = XSPH off, the default; PySPH's own default is 0.5)")
    p.add_argument("--gamma", type=float, default=7.0, help="Tait exponent (default 7)")
    p.add_argument("--n-layers", type=float, default=2.0,
                   help="periodic ghost depth in units of the support 3h (DomainManager default 2.0; "
                        "1.0 is the least that is correct)")
    p.add_argument("--nnps", default="ll", help="PySPH NNPS (default ll = LinkedListNNPS, the Application's)")
    p.add_argument("--no-neighbour-count", action="store_true", help="skip the neighbour statistics")
    return p.parse_args(argv)


def load_positions(path):
    import numpy as np

    with np.load(path) as f:
        data = {k: f[k] for k in f.files}
    x = np.ascontiguousarray(data["x"], dtype=np.float64)
    if x.ndim != 2 or x.shape[1] != 3:
        raise SystemExit(f"{path}: x must be (N, 3), got {x.shape}")
    v = data.get("v")
    v = np.zeros_like(x) if v is None else np.ascontiguousarray(v, dtype=np.float64)
    out = {"x": x, "v": v}
    for key in ("dx", "h", "rho0", "c0"):
        out[key] = float(data[key])
    for key in ("box_lo", "box_hi"):
        out[key] = np.asarray(data[key], dtype=np.float64).reshape(3)
    return out


def make_app(data, opts, output_dir):
    from pysph.base.kernels import QuinticSpline
    from pysph.base.nnps import DomainManager
    from pysph.base.utils import get_particle_array
    from pysph.solver.application import Application
    from pysph.sph.basic_equations import XSPHCorrection
    from pysph.sph.scheme import WCSPHScheme

    dx, h, rho0, c0 = data["dx"], data["h"], data["rho0"], data["c0"]
    lo, hi = data["box_lo"], data["box_hi"]
    dt = opts.dt_factor * h / c0

    class PeriodicBoxWCSPH(Application):
        def create_scheme(self):
            return WCSPHScheme(
                ["fluid"], [], dim=3, rho0=rho0, c0=c0, h0=h, hdx=h / dx, gamma=opts.gamma,
                alpha=opts.alpha, beta=0.0, nu=0.0,
            )

        def configure_scheme(self):
            # tf and pfreq far beyond the run: the step count (--max-steps) ends it, nothing is written
            self.scheme.configure_solver(
                kernel=QuinticSpline(dim=3), dt=dt, tf=1.0e30, pfreq=1 << 30, adaptive_timestep=False,
            )

        def create_equations(self):
            equations = self.scheme.get_equations()
            for group in equations:
                for eq in group.equations:
                    if isinstance(eq, XSPHCorrection):
                        eq.eps = opts.xsph_eps
            return equations

        def create_domain(self):
            return DomainManager(
                xmin=lo[0], xmax=hi[0], ymin=lo[1], ymax=hi[1], zmin=lo[2], zmax=hi[2],
                periodic_in_x=True, periodic_in_y=True, periodic_in_z=True, n_layers=opts.n_layers,
            )

        def create_particles(self):
            x, v = data["x"], data["v"]
            fluid = get_particle_array(
                name="fluid", x=x[:, 0].copy(), y=x[:, 1].copy(), z=x[:, 2].copy(),
                u=v[:, 0].copy(), v=v[:, 1].copy(), w=v[:, 2].copy(),
                m=rho0 * dx ** 3, h=h, rho=rho0,
            )
            self.scheme.setup_properties([fluid])
            fluid.rho[:] = rho0
            return [fluid]

    app = PeriodicBoxWCSPH(fname="pysph_wcsph3d", output_dir=output_dir)
    argv = [
        "--disable-output", "--quiet", "--directory", output_dir,
        "--max-steps", str(opts.warmup + opts.steps), "--timestep", repr(dt),
        "--nnps", opts.nnps, "--loglevel", "warning",
    ]
    argv.append("--openmp" if opts.openmp else "--no-openmp")
    return app, argv, dt


def neighbour_stats(app):
    """Neighbours within PySPH's support (r < 3h, self included) of every real fluid particle, from the
    solver's NNPS after the run (sources = the fluid array with its periodic ghosts)."""
    import numpy as np
    from cyarray.carray import UIntArray

    nnps = app.nnps
    nnps.update()
    fluid = app.particles[0]
    real = np.flatnonzero(fluid.tag == 0)
    nbrs = UIntArray()
    counts = np.empty(real.size, dtype=np.int64)
    nnps.set_context(0, 0)
    for k, i in enumerate(real):
        nnps.get_nearest_particles(0, 0, int(i), nbrs)
        counts[k] = nbrs.length
    return {"mean": float(counts.mean()), "min": int(counts.min()), "max": int(counts.max())}


def main(argv=None):
    opts = parse_args(argv)
    if opts.threads is not None:
        os.environ["OMP_NUM_THREADS"] = str(opts.threads)
    import numpy as np
    import pysph
    from pysph.base import omp_threads

    if opts.openmp and opts.threads is not None:
        omp_threads.set_number_of_threads(opts.threads)

    data = load_positions(opts.positions)
    n = data["x"].shape[0]
    tmp = tempfile.mkdtemp(prefix="pysph_wcsph3d_")
    try:
        app, app_argv, dt = make_app(data, opts, tmp)
        t0 = time.perf_counter()
        app.setup(app_argv)  # generates, compiles (or loads from ~/.pysph) and sets the solver up
        setup_s = time.perf_counter() - t0

        stamps = []
        app.solver.add_post_step_callback(lambda solver: stamps.append(time.perf_counter()))
        fluid = app.particles[0]
        n_real = int(np.count_nonzero(fluid.tag == 0))
        n_ghost = int(fluid.get_number_of_particles()) - n_real
        load_before = os.getloadavg()
        t_start = time.perf_counter()
        app.solver.solve(show_progress=False)
        t_end = time.perf_counter()
        load_after = os.getloadavg()
        if len(stamps) != opts.warmup + opts.steps:
            raise SystemExit(f"solver ran {len(stamps)} steps, expected {opts.warmup + opts.steps}")
        seconds = stamps[-1] - stamps[opts.warmup - 1] if opts.warmup > 0 else stamps[-1] - t_start
        warm_s = stamps[opts.warmup - 1] - t_start if opts.warmup > 0 else 0.0

        n_after = int(np.count_nonzero(fluid.tag == 0))
        finite = bool(np.all(np.isfinite(fluid.rho)) and np.all(np.isfinite(fluid.u)))
        rho = fluid.rho[fluid.tag == 0]
        speed = np.sqrt(fluid.u ** 2 + fluid.v ** 2 + fluid.w ** 2)[fluid.tag == 0]
        nbr = None if opts.no_neighbour_count else neighbour_stats(app)
        threads = omp_threads.get_number_of_threads() if opts.openmp else 1
        eq_text = [str(g) for g in app.equations]
    finally:
        shutil.rmtree(tmp, ignore_errors=True)

    result = {
        "code": "PySPH",
        "pysph_version": pysph.__version__,
        "python": platform.python_version(),
        "n_particles": n,
        "n_real_after": n_after,
        "n_ghost": n_ghost,
        "steps": opts.steps,
        "warmup_steps": opts.warmup,
        "seconds": seconds,
        "seconds_per_step": seconds / opts.steps,
        "particle_steps_per_s": n * opts.steps / seconds,
        "setup_seconds": setup_s,
        "warmup_seconds": warm_s,
        "total_solve_seconds": t_end - t_start,
        "openmp": opts.openmp,
        "threads": threads,
        "omp_schedule": "dynamic,64" if opts.openmp else None,
        "precision": "f64",
        "scheme": "WCSPHScheme (pysph.sph.scheme)",
        "equations": ["TaitEOS(gamma=%g)" % opts.gamma, "ContinuityEquation",
                      "MomentumEquation(alpha=%g, beta=0)" % opts.alpha,
                      "XSPHCorrection(eps=%g)" % opts.xsph_eps],
        "equations_repr": eq_text,
        "integrator": "PECIntegrator + WCSPHStep (one force evaluation per step)",
        "kernel": "QuinticSpline(dim=3)",
        "support_over_h": 3.0,
        "h": data["h"],
        "dx": data["dx"],
        "h_over_dx": data["h"] / data["dx"],
        "dt": dt,
        "rho0": data["rho0"],
        "c0": data["c0"],
        "box_lo": data["box_lo"].tolist(),
        "box_hi": data["box_hi"].tolist(),
        "periodic": [True, True, True],
        "ghost_layers_over_support": opts.n_layers,
        "nnps": type(app.nnps).__name__,
        "neighbours_per_particle": nbr,
        "final_state": {"finite": finite, "rho_min": float(rho.min()), "rho_max": float(rho.max()),
                        "speed_max": float(speed.max())},
        "loadavg_before": list(load_before),
        "loadavg_after": list(load_after),
        "cpu_count": os.cpu_count(),
        "machine": platform.processor() or platform.machine(),
        "command": " ".join([sys.executable] + sys.argv),
    }
    text = json.dumps(result, indent=2)
    if opts.out:
        with open(opts.out, "w") as f:
            f.write(text + "\n")
    print(text)


if __name__ == "__main__":
    main()
