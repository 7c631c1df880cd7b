"""Small set-ups built directly on `Setup` (no scene), shared by the core tests."""
import numpy as np

from tisph.io import checkpoint
from tisph.model.numerics import derive, derive_from
from tisph.model.setup import FLUID, Phase, Setup, lattice

EMPTY_RUNNER = checkpoint.RunnerState(0.0, 0.0, [], {}, {}, [], None, None)  # a runner state at t = 0


def periodic_box(dim, n_side, length=1.0, h_factor=1.0, phases=(Phase(1.0, 0.1),), phase_of=None,
                 jitter=0.0, velocity=None, seed=0):
    """A fully periodic box [0, length]^dim filled with a cell-centred lattice of n_side^dim particles.

    phase_of(x) -> phase index per particle; jitter in units of dx; velocity(x, rng) -> (N, dim) array.
    """
    rng = np.random.default_rng(seed)
    dx = length / n_side
    lo, hi = np.zeros(dim), np.full(dim, length)
    x = lattice(lo, hi, dx)
    if jitter:
        x = x + jitter * dx * rng.uniform(-1.0, 1.0, x.shape)
    phase = np.zeros(len(x), int) if phase_of is None else np.asarray(phase_of(x), int)
    v = None if velocity is None else np.asarray(velocity(x, rng), float)
    return Setup(dim=dim, dx=dx, h_factor=h_factor, box_lo=lo, box_hi=hi, axes=("periodic",) * dim, x=x,
                 phase=phase, kind=np.full(len(x), FLUID), phases=tuple(phases), v=v)


def disturb_shear_drop(st, rng) -> None:
    """A shear-drop set-up pushed far from rest, in place: fluid positions jittered by 0.15 dx (folded back into
    the box at a mirror axis), the shear profile v_x = G z plus Gaussian noise of 0.2, and Gamma random in
    [0.5, 1.5], so that particles cross the band edges and every surfactant flux is busy."""
    fl = st.kind == FLUID
    x = st.x.copy()
    x[fl] += 0.15 * st.dx * rng.uniform(-1.0, 1.0, x[fl].shape)
    for axis in (a for a, mode in enumerate(st.axes) if mode == "mirror"):
        lo, hi = st.box_lo[axis], st.box_hi[axis]
        x[fl, axis] = np.where(x[fl, axis] < lo, 2 * lo - x[fl, axis], x[fl, axis])
        x[fl, axis] = np.where(x[fl, axis] > hi, 2 * hi - x[fl, axis], x[fl, axis])
    v = np.zeros_like(x)
    v[fl, 0] = x[fl, -1]
    v[fl] += 0.2 * rng.normal(size=v[fl].shape)
    st.x, st.v = x, v
    st.gamma_init = 1.0 + 0.5 * rng.uniform(-1.0, 1.0, len(x))


UNIT_FACTORS = {"cfl": 1.0, "viscous": 1.0, "capillary": 1.0, "surfactant": 1.0}  # each limit's quoted coefficient


def make_solver(setup, dt_factor=1.0, factors=None, **kwargs):
    """A Solver of a Setup with its derived numerics: the default step factors, or `factors` (e.g. UNIT_FACTORS,
    for a test sized by a number of steps of the step before the factors)."""
    from tisph.sph.solver import Solver

    return Solver(setup, derive(setup, dt_factor, **(factors or {})), **kwargs)


def scene_setup(name, dim, res, **overrides):
    """A scene's resolved values and its Setup, as prepare() builds them (no runner, nothing written):
    (scene, values, setup)."""
    from tisph.scenes import SCENES

    scene = SCENES[name]
    values = scene.resolve(overrides)
    return scene, values, scene.build(values, dim, res)


def scene_solver(setup, values, fused=True, density_error_bound=None):
    """A Solver for a scene's Setup with the scene's numerics, as the runner makes it (time-step factor,
    density variation, density bound and curvature from the values; the bound replaceable)."""
    from tisph.sph.solver import Solver

    bound = values["density_error_bound"] if density_error_bound is None else density_error_bound
    options = {"curvature": values["curvature"]} if "curvature" in values else {}  # scenes with an interface
    return Solver(setup, derive_from(setup, values), bound, fused=fused,
                  **options)


def record(scene, values, sim, t_end, every=10):
    """Step sim to t_end with a diagnostics row (measure() and the scene's columns) at the start, every
    `every` steps and at the end, as the runner writes them: (rows, the scene's metrics of them)."""
    rows = []

    def row():
        rows.append({"t": sim.t, "step": sim.steps, **sim.measure(), **scene.columns(sim, values, sim.snapshot())})

    row()
    while sim.t < t_end - 1e-12:
        sim.step()
        if sim.steps % every == 0:
            row()
    if rows[-1]["step"] != sim.steps:
        row()
    return rows, scene.metrics(sim, values, rows)


# One canonical two-phase periodic box per dimension, shared by the density, conservation, rest and failure
# tests: Taichi bakes the geometry (n, box, support) into its kernels, so reusing one geometry lets the
# offline cache compile it once for the whole suite.
TWO_PHASES = (Phase(1.0, 0.1), Phase(2.0, 1.0))  # density ratio 2, viscosity contrast 10
N_SIDE = {2: 20, 3: 10}  # L = 1: the smallest lattice with L >= 3 supports at h = dx in 3D


def two_phase_box(dim, **kwargs):
    """The canonical box: lower half (z < 0.5) phase 0, upper half phase 1."""
    return periodic_box(dim, N_SIDE[dim], phases=TWO_PHASES, phase_of=lambda x: x[:, -1] > 0.5, **kwargs)


def couette_solver(dim, **overrides):
    """A couette scene (tisph/scenes/couette.py) at res 10 built straight into a Solver, without the runner."""
    scene, values, setup = scene_setup("couette", dim, 10, **overrides)
    return scene, scene_solver(setup, values)
