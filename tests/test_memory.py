"""The memory check (tisph/app/memory.py): particle counts before building, bytes per particle, the refusal."""
import math

import numpy as np
import pytest

from tisph.app import memory
from tisph.model.params import InputError
from tisph.scenes import SCENES

# (scene, dim, res, overrides): every scene in 2D and 3D at a small res, plus the geometry options
COUNT_CASES = [(name, dim, 10 if name == "couette" else 5, {}) for name in SCENES for dim in (2, 3)] + [
    ("shear_drop", 3, 4, {"half_y": "true"}),
    ("shear_drop", 2, 5, {"h_factor": "1.5"}),  # 5 wall layers
    ("shear_drop", 3, 4, {"Lx": "5", "Ly": "3", "Lz": "2.5", "h_factor": "1.3"}),
    ("shear_drop", 2, 12.5, {}),  # fractional res: 8R x 4R is 100 x 50 spacings
    ("static_drop", 3, 12.5, {}),
    ("couette", 3, 10, {"y_boundary": "periodic", "Lz": "2"}),
    ("oscillating_drop", 2, 4, {"box": "7"}),
]


@pytest.mark.parametrize("name, dim, res, overrides", COUNT_CASES)
def test_estimate_particles_is_the_built_count(name, dim, res, overrides):
    scene = SCENES[name]
    values = scene.resolve(overrides)
    assert scene.estimate_particles(values, dim, res) == len(scene.build(values, dim, res).x)


def field_bytes(obj, seen=None) -> list:
    """(shape, bytes) of every Taichi field reachable from a solver's attributes (its terms, grid, scratch)."""
    from taichi.lang.field import Field
    from taichi.lang.matrix import MatrixField
    from taichi.lang.util import to_numpy_type

    seen = set() if seen is None else seen
    if id(obj) in seen:
        return []
    seen.add(id(obj))
    if isinstance(obj, Field):
        if not obj.shape:  # 0-D (struct) fields: scalars
            return []
        size = math.prod(obj.shape) * (obj.n * obj.m if isinstance(obj, MatrixField) else 1)
        return [(obj.shape, size * np.dtype(to_numpy_type(obj.dtype)).itemsize)]
    if isinstance(obj, (list, tuple)):
        items = obj
    elif isinstance(obj, dict):
        items = obj.values()
    elif type(obj).__module__.startswith("tisph.") and hasattr(obj, "__dict__"):
        items = vars(obj).values()
    else:
        return []
    return [entry for item in items for entry in field_bytes(item, seen)]


def table_bytes(dim, precision, capacity, surface_tension, surfactant, soluble, memory_kind="fields"):
    """Bytes per particle of the TABLE rows of one kind, without the cell tables."""
    sizes = {"real": memory.PRECISION_BYTES[precision], **memory.UNIT_BYTES}
    on = {"": True, "st": surface_tension, "sf": surfactant, "sb": soluble}
    total = 0
    for kind, when, unit, count, _ in memory.TABLE:
        if kind != memory_kind or not on[when] or count == "cells":
            continue
        total += (capacity if count == "capacity" else count[0] + count[1] * dim) * sizes[unit]
    return total


# (scene, dim, res, overrides, precision, surface tension, surfactant, soluble)
SOLVER_CASES = [
    ("couette", 2, 10, {}, "f64", False, False, False),
    ("surfactant_diffusion", 2, 5, {}, "f32", True, True, False),
    ("static_drop", 3, 5, {}, "f64", True, False, False),
    ("shear_drop", 3, 4, {"half_y": "true", "gamma0": "1"}, "f64", True, True, False),
    ("shear_drop", 2, 5, {"gamma0": "1", "soluble_in": "both"}, "f64", True, True, True),
]


@pytest.mark.parametrize("name, dim, res, overrides, precision, st, sf, sb", SOLVER_CASES)
def test_bytes_per_particle_match_the_solver_fields(monkeypatch, name, dim, res, overrides, precision, st, sf,
                                                    sb):
    """The fields rows of TABLE are the per-particle fields a real Solver allocates, byte for byte; the cell
    tables stay below their row; the whole estimate is the fields plus the numpy part. The solver's kernels
    are not needed for its allocations, so they are skipped (no compilation: the test takes seconds)."""
    from builders import scene_solver
    from tisph.sph.soluble import BulkTerms
    from tisph.sph.solver import Solver, init_taichi
    from tisph.sph.surfactant import SurfactantTerms

    init_taichi("cpu", precision)  # a fresh runtime: no field of an earlier test is touched
    monkeypatch.setattr(Solver, "refresh", lambda self: None)
    monkeypatch.setattr(Solver, "_read_flags", lambda self: np.zeros(4))
    monkeypatch.setattr(SurfactantTerms, "seed", lambda self, gamma: None)
    monkeypatch.setattr(BulkTerms, "seed", lambda self, c: None)
    scene = SCENES[name]
    values = scene.resolve(overrides)
    setup = scene.build(values, dim, res)
    sim = scene_solver(setup, values)
    n = sim.n
    assert (sim.surface_tension, sim.has_surfactant, sim.has_bulk) == (st, sf, sb) == scene.interface_options(values)
    grid = sim.grid
    cell_fields = field_bytes([grid.cell_count, grid.cell_start, grid.block_total, grid.block_offset])
    fields = field_bytes(sim, seen={id(f) for f in (grid.cell_count, grid.cell_start, grid.block_total,
                                                    grid.block_offset)})
    per_particle = sum(b for shape, b in fields if shape[0] == n)  # the others: per-phase fields
    assert per_particle == n * table_bytes(dim, precision, sim.grid.capacity, st, sf, sb), \
        "a per-particle field was added or removed: update memory.TABLE"
    cells = sum(b for shape, b in cell_fields)  # cell_count, cell_start, prefix-sum blocks
    cell_row = n * 2 * 2 * (memory.CELLS_PER_SUPPORT * setup.dx / sim.numerics.support) ** dim * 4
    assert cells <= cell_row, (cells, cell_row)
    est = memory.estimate(scene, values, dim, res, precision)
    assert est.particles == n
    assert est.fields == pytest.approx(per_particle + cell_row, rel=1e-9)
    assert est.host - memory.PROCESS_BYTES == pytest.approx(n * table_bytes(dim, precision, 0, st, sf, sb, "host"))


def lattice_neighbours(dim: int, radius: float) -> int:
    """Sites of the unit lattice at distance 0 < r < radius from a site, counted one by one."""
    axis = np.arange(-math.ceil(radius), math.ceil(radius) + 1)
    r = np.linalg.norm(np.stack(np.meshgrid(*([axis] * dim)), -1).reshape(-1, dim), axis=1)
    return int(np.sum((r > 0) & (r < radius)))


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("support", [2.0, 3.0, 4.5])  # Wendland at h = dx; quintic at h = dx and 1.5 dx
def test_row_capacity_holds_twice_the_lattice_neighbours(dim, support):
    """The neighbour rows have room for twice the neighbours of a lattice particle (counted here site by site:
    24 in 2D and 92 in 3D at a 3 dx support), so a compression far beyond the density bound still fits."""
    assert memory.row_capacity(dim, support * 0.1, 0.1) >= 2 * lattice_neighbours(dim, support)


def test_per_particle_sizes():
    """The neighbour table (capacity x int32) is most of the per-particle fields in 3D (968 of 1300 bytes at
    f64 with surface tension) and half of them in 2D (288 of 548); f32, no surface tension and no surfactant
    need less (TABLE itself is checked against a real Solver's fields above)."""
    def per(dim, precision="f64", st=True, sf=False, part="both"):
        dx = 0.1
        cap = memory.row_capacity(dim, 3.0 * dx, dx)
        b = memory.bytes_per_particle(dim, precision, cap, 3.0, st, sf)
        return b["fields"] + b["host"] if part == "both" else b[part]

    entries = {dim: 4 * memory.row_capacity(dim, 0.3, 0.1) for dim in (2, 3)}
    assert entries[3] > 0.7 * per(3, part="fields") and entries[2] > 0.5 * per(2, part="fields")
    assert per(3, "f32") < per(3) and per(3, st=False) < per(3) < per(3, sf=True) and per(2) < per(3)


def test_res_400_in_3d_is_refused_with_the_estimate_and_the_memory():
    scene = SCENES["shear_drop"]
    values = scene.resolve({})
    est = memory.estimate(scene, values, 3, 400)
    assert est.particles == 3200 * 1600 * 1600 + 2 * 3 * 3200 * 1600  # lattice + 3 wall layers at both ends
    with pytest.raises(InputError) as err:
        memory.check_memory(scene, values, 3, 400, available=int(22.9e9))
    assert str(err.value) == (f"--res 400 in 3D needs about {memory.format_bytes(est.needed())} (8.2e9 particles) "
                              "but 22.9 GB of memory is available: lower --res or the box size")
    assert est.needed() > 1e13  # ~14 TB
    with pytest.raises(InputError, match=r"of host memory \(8\.2e9 particles; the cuda device memory is not "
                                         r"checked\) but 22\.9 GB"):
        memory.check_memory(scene, values, 3, 400, "cuda", available=int(22.9e9))
    assert est.needed("cuda") < est.needed("cpu") == est.needed("metal")


def test_check_memory_limit_and_unknown_memory(monkeypatch):
    scene = SCENES["static_drop"]
    values = scene.resolve({})
    need = memory.estimate(scene, values, 2, 20).needed()
    memory.check_memory(scene, values, 2, 20, available=math.ceil(need / memory.LIMIT) + 1)
    with pytest.raises(InputError, match="--res 20 in 2D needs about"):
        memory.check_memory(scene, values, 2, 20, available=int(need / memory.LIMIT) - 1)
    assert memory.available_bytes() > 0  # Linux: /proc/meminfo
    monkeypatch.setattr(memory, "available_bytes", lambda: None)
    memory.check_memory(scene, values, 3, 400)  # memory unknown: nothing is checked


def test_prepare_refuses_before_building(monkeypatch):
    """run.prepare() checks the memory before scene.build(): the refused run never builds a particle array."""
    from tisph.app.run import RunRequest, prepare
    from tisph.scenes.shear_drop import ShearDrop

    def no_build(self, values, dim, res):
        raise AssertionError("build() called")

    monkeypatch.setattr(ShearDrop, "build", no_build)
    with pytest.raises(InputError, match=r"^--res 400 in 3D needs about .* TB \(8\.2e9 particles\)"):
        prepare(RunRequest(scene="shear_drop", dim=3, res=400, out="unused"))


def test_formats():
    assert memory.format_bytes(2.1e12) == "2.1 TB" and memory.format_bytes(22.9e9) == "22.9 GB"
    assert memory.format_bytes(512e6) == "512.0 MB" and memory.format_bytes(12) == "12 B"
    assert memory.format_count(8_222_720_000) == "8.2e9" and memory.format_count(9_960_000) == "1.0e7"
    assert memory.format_count(147200) == "147200"
