"""What every scene shares: numerical parameters, box geometry, and the interface the runner uses."""
from __future__ import annotations

import math

import numpy as np

from tisph.model.kernels import KERNELS, SUPPORT_FACTOR
from tisph.model.numerics import DENSITY_VARIATION, STEP_FACTOR_DEFAULT, STEP_FACTOR_MAX
from tisph.model.params import InputError, Param, ParamSet
from tisph.model.setup import FLUID, WALL, Setup, lattice, wall_layers

LIMIT_NAMES = {"cfl": "the CFL limit 0.25 h/(c + |v|max)", "viscous": "the viscous limit 0.125 h^2/nu",
               "capillary": "the surface-tension limit", "surfactant": "the surfactant sub-step limit"}
NUMERICAL = (
    Param("h_factor", 1.0, "-", "smoothing length h / particle spacing dx", 1.0, 2.0),
    Param("kernel", "quintic", "-", "smoothing kernel (model/kernels.py): the paper's quintic spline (support 3h) or "
          "Wendland C2 / C4 (support 2h: at h_factor 1.5 they reach as far as the quintic at 1)", choices=KERNELS),
    Param("dt_factor", 1.0, "-", "common safety factor on the adaptive time step (times each limit's own)", 0.05,
          1.5),
    *(Param(f"{limit}_factor", STEP_FACTOR_DEFAULT[limit], "-", f"safety factor of {what} (DT)", 0.05,
            STEP_FACTOR_MAX[limit]) for limit, what in LIMIT_NAMES.items()),
    Param("density_variation", DENSITY_VARIATION, "-", "admissible density variation delta of the sound-speed "
          "analysis", 0.001, 0.05),
    Param("density_error_bound", 0.1, "-", "stop (exit 3) when |rho/rho0 - 1| exceeds this", 0.01, 0.5),
    Param("curvature", "tangential", "-", "curvature normalisation (sph/interface.py): tangential second moment or "
          "the paper's reproducing divergence", choices=("tangential", "reproducing")),
)


Y_BOUNDARY = Param("y_boundary", "mirror", "-", "3D y planes: symmetry (mirror, the paper's choice) or periodic",
                   choices=("mirror", "periodic"))


def shear_box_axes(values: dict, dim: int) -> tuple:
    """x periodic, y mirror or periodic (3D), z moving walls."""
    return ("periodic",) + ((values["y_boundary"],) if dim == 3 else ()) + ("wall",)


class Scene:
    """A named flow set-up: parameters with ranges, the particle model, and scene-specific diagnostics."""

    name = ""
    help = ""
    reference_length = "R"  # what --res counts particles per
    dims = (2, 3)
    default_res = 10
    default_t_end = 1.0
    params: ParamSet

    def resolve(self, overrides: dict) -> dict:
        values = self.params.resolve(overrides)
        check_step_factors(values)
        return values

    def check(self, values: dict, dim: int, res: float) -> None:
        """The input checks of build() that need no particle (box lengths against dx and the kernel support,
        the parameter pairs a build refuses); InputError. build() makes them first, and `sweep` makes them on
        its client, which builds nothing. This default: the shear box of box_bounds and shear_box_axes."""
        lo, hi = box_bounds(values, dim)
        axes = shear_box_axes(values, dim)
        check_resolution(values, lo, hi, 1.0 / res, periodic_axes=[a for a, m in enumerate(axes) if m == "periodic"])

    def build(self, values: dict, dim: int, res: float) -> Setup:
        raise NotImplementedError

    def estimate_particles(self, values: dict, dim: int, res: float) -> int:
        """The number of particles build() creates, from the geometry alone (no arrays; tisph/app/memory.py checks it
        before building): the lattice of box_bounds with wall_layer_count layers at both z ends. Scenes with
        another box override it."""
        lo, hi = box_bounds(values, dim)
        return lattice_count(lo, hi, 1.0 / res, wall_layer_count(values))

    def interface_options(self, values: dict) -> tuple[bool, bool, bool]:
        """(surface tension, surfactant, soluble): whether the solver will allocate InterfaceTerms,
        SurfactantTerms and BulkTerms (for the memory estimate). All by default, an upper bound; scenes that
        know better override it."""
        return True, True, True

    def columns(self, sim, values: dict, snap: dict, previous: dict | None = None) -> dict:
        """Scene-specific diagnostics at an output time (one row of diagnostics.csv); snap is the output's
        sim.snapshot(), taken once by the caller, previous the snapshot of the row before (None at the first
        row, or where the caller keeps none)."""
        return {}

    def history_columns(self, rows: list) -> dict:
        """Columns that depend on the rows so far (the current one last), added to the current row."""
        return {}

    def metrics(self, sim, values: dict, history: list) -> dict:
        """Final scene metrics for summary.json."""
        return {}


def check_step_factors(values: dict):
    """Each limit's factor times dt_factor within STEP_FACTOR_MAX (each alone is within it by its range)."""
    for limit, top in STEP_FACTOR_MAX.items():
        product = values["dt_factor"] * values[f"{limit}_factor"]
        if product > top * (1 + 1e-12):
            raise InputError(f"parameters 'dt_factor' x '{limit}_factor' = {product:g}: allowed at most {top:g}, "
                             f"the largest {limit} factor benchmarks/dt_limits.py finds stable")


def with_numerics(*params) -> ParamSet:
    return ParamSet(tuple(params) + NUMERICAL)


def box_bounds(values: dict, dim: int, scale: float = 1.0):
    """Fluid domain centred at the origin: Lx (x) [, Ly (y)], Lz (z), in units of the reference length."""
    names = ("Lx", "Lz") if dim == 2 else ("Lx", "Ly", "Lz")
    half = np.array([values[k] * scale / 2 for k in names])
    return -half, half


def check_resolution(values: dict, lo, hi, dx: float, periodic_axes):
    """Box lengths must be whole numbers of dx, and periodic lengths at least 3 kernel supports."""
    support = support_in_dx(values) * dx
    names = ("Lx", "Lz") if len(lo) == 2 else ("Lx", "Ly", "Lz")
    for a, name in enumerate(names):
        length = hi[a] - lo[a]
        cells = length / dx
        if abs(cells - round(cells)) > 1e-6:
            raise InputError(f"parameter '{name}' = {length:g} is not a whole number of particle spacings "
                             f"dx = {dx:g}: choose --res so that {name} * res is an integer")
        if a in periodic_axes and length < 3 * support:
            raise InputError(f"parameter '{name}' = {length:g} is too short for the kernel: a periodic length "
                             f"needs at least 3 kernel supports ({support:g} each); raise --res or {name}")


def fill_box(lo, hi, dx, layers: int, walls: bool):
    """Lattice fluid particles in the box and, if asked, dummy wall layers at both z ends."""
    fluid = lattice(lo, hi, dx)
    if not walls:
        return fluid, np.full(len(fluid), FLUID)
    wall = wall_layers(lo, hi, dx, layers)
    kind = np.r_[np.full(len(fluid), FLUID), np.full(len(wall), WALL)]
    return np.concatenate([fluid, wall]), kind


def lattice_count(lo, hi, dx: float, layers: int = 0) -> int:
    """len() of fill_box(lo, hi, dx, layers, walls=layers > 0), without building it: the same per-axis counts
    as setup.lattice, plus `layers` wall layers at both z ends spanning the other axes (Python ints: exact)."""
    cells = [int(round((hi[a] - lo[a]) / dx)) for a in range(len(lo))]
    return math.prod(cells) + 2 * layers * math.prod(cells[:-1])


def support_in_dx(values: dict) -> float:
    """The kernel support radius in units of dx (3 h_factor for the quintic, 2 h_factor for Wendland)."""
    return SUPPORT_FACTOR[values["kernel"]] * values["h_factor"]


def wall_layer_count(values: dict) -> int:
    """Enough dummy layers to fill the kernel support."""
    return int(np.ceil(support_in_dx(values) - 1e-9))
