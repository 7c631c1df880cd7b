"""Memory check before anything is allocated: estimate what a run needs and refuse one that cannot fit.

tisph/app/run.py prepare() calls check_memory() after the parameters are resolved and before scene.build(): at
--res 400 in 3D the lattice alone is 8e9 particles, and numpy would die with a MemoryError traceback (or the
machine would swap) long before the first step. A run whose estimate exceeds LIMIT (90 %) of the available
memory is refused with one line (InputError: exit code 2, nothing written).

Particles: Scene.estimate_particles(values, dim, res) counts them from the box and the wall layers, exactly as
build() creates them, without building anything (tests/test_memory.py checks it against len(setup.x)).

Bytes per particle: TABLE, one row per group of per-particle arrays, "fields" (Taichi fields: packed, exactly
n entries each) or "host" (numpy). d is the dimension; unit "real" is the solver's precision (4 bytes with
--precision f32, 8 with f64), "i32" 4 bytes, "f64" 8 bytes (numpy float64 / int64, whatever the precision).
Count "capacity" is the neighbour row capacity row_capacity(dim, support, dx) of tisph/sph/neighbors.py (72 in 2D, 242
in 3D for the quintic kernel at h = dx): the n x capacity int32 `entries` table dominates (1 kB of the 1.7 kB
per particle in 3D at f64). Count "cells" is the cell tables, 2 int32 per grid cell: a cell is at least
1/CELLS_PER_SUPPORT of a support wide, so there are at most (CELLS_PER_SUPPORT dx / support)^d cells per
particle, doubled for the empty margin the grid keeps beyond the wall layers. Rows "st" exist only with
surface tension (tisph/sph/interface.py), "sf" only with surfactant (tisph/sph/surfactant.py):
Scene.interface_options says which.
The host rows: the Setup the scene builds (kept for the whole run), Solver._load's staging copy, two snapshots
(the runner keeps the last good one while it takes the next) and the scene diagnostics' temporaries at an
output. tests/test_memory.py checks the fields rows against the fields of real Solvers. Per-phase and 0-D
fields are negligible. Not counted: build()'s temporaries (about two more copies of x, freed before the fields
exist), a LiveParameters rebuild (another Setup), and checkpoint writing (state, snapshot and their .npz buffer,
about two more snapshots while it lasts). PROCESS_BYTES is added once: interpreter, numpy, the Taichi runtime
with its compiled kernels, matplotlib (a tiny run peaks at about 180 MB resident). Measured peak resident
memory, static_drop, 2 steps with a diagnostics row each, f64, cpu: 2D res 200 (640k particles) 732 MB for
an estimate of 857 MB; 3D res 20 (512k particles) 1.04 GB for an estimate of 1.18 GB (the slopes between res
100 and 200 in 2D, 10 and 20 in 3D, 881 and 1703 bytes per particle, against the table's 871 and 1717 at
the time; with the fields added since, the grid's tag among them, the table gives 884 and 1732).

Available memory: MemAvailable of /proc/meminfo (os.sysconf's available physical pages where there is none),
lowered to the headroom of a cgroup memory limit when the process runs under one (containers), reclaimable
page cache not counted as used. On cuda and vulkan the Taichi fields live in device memory, whose size is
not known here: only host memory is checked, for the host rows (and PROCESS_BYTES); the device memory is not
checked at all. On cpu and metal (Apple's unified memory) everything is host memory. Where the available
memory cannot be read, nothing is checked.
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass

from tisph.model.grid import CELLS_PER_SUPPORT, row_capacity
from tisph.model.params import InputError
from tisph.scenes.base import support_in_dx

LIMIT = 0.9  # refuse a run whose estimate exceeds this share of the available memory
PROCESS_BYTES = 300e6  # the process itself, whatever the particle count
DEVICE_ARCHS = ("cuda", "vulkan")  # Taichi fields in device memory, not checked here
UNIT_BYTES = {"i32": 4, "f64": 8}  # "real": 4 or 8 by precision
PRECISION_BYTES = {"f32": 4, "f64": 8}

# memory, with ("" always, "st" surface tension, "sf" surfactant), unit, count per particle ((a, b): a + b d
# numbers; "capacity", "cells": see the docstring), arrays (where they are allocated)
TABLE = (
    ("fields", "", "real", (0, 4), "x, v, acc, v_visc (sph/solver.py _allocate)"),
    ("fields", "", "real", (3, 0), "rho, vol, p (sph/solver.py _allocate)"),
    ("fields", "", "i32", (3, 0), "phase, kind, pid (sph/solver.py _allocate)"),
    ("fields", "", "real", (0, 3), "scratch copies of x, v, acc for the cell sort (sph/neighbors.py register)"),
    ("fields", "", "i32", (3, 0), "scratch copies of phase, kind, pid (sph/neighbors.py register)"),
    ("fields", "", "i32", (5, 0), "cell_of, perm, unranked, count, tag (sph/neighbors.py NeighbourGrid)"),
    ("fields", "", "real", (1, 0), "kernel_sum (sph/neighbors.py NeighbourGrid)"),
    ("fields", "", "i32", "capacity", "entries: n x capacity neighbour codes (sph/neighbors.py NeighbourGrid)"),
    ("fields", "", "i32", "cells", "cell_count, cell_start (sph/neighbors.py NeighbourGrid)"),
    ("fields", "st", "real", (2, 2), "grad_c, normal, area, curvature (sph/interface.py)"),
    ("fields", "st", "i32", (2, 0), "has_normal, members (sph/interface.py)"),
    ("fields", "st", "i32", (1, 0), "near: particles with another phase in reach (sph/neighbors.py)"),
    ("fields", "sf", "real", (8, 1), "mass, rate, gamma, alpha, tau, outflow, limiter, share, grad_gamma "
                                     "(sph/surfactant.py)"),
    ("fields", "sf", "real", (1, 0), "scratch copy of the surfactant mass (sph/neighbors.py register)"),
    ("fields", "sb", "real", (8, 0), "mass, conc, rate, ads_out, limiter, weight, adsorb, desorb (sph/soluble.py)"),
    ("fields", "sb", "i32", (3, 0), "code, paired, partners (sph/soluble.py)"),
    ("fields", "sb", "real", (1, 0), "scratch copy of the bulk surfactant mass (sph/neighbors.py register)"),
    ("host", "", "f64", (2, 2), "Setup.x, Setup.v (float64), Setup.phase, Setup.kind (int64) (model/setup.py)"),
    ("host", "", "f64", (0, 1), "from_numpy staging: one (n, d) float64 copy at a time (sph/solver.py _load)"),
    ("host", "sf", "f64", (1, 0), "initial Gamma per particle (Setup.initial_gamma)"),
    ("host", "sb", "f64", (1, 0), "initial C per particle (Setup.initial_concentration)"),
    ("host", "", "real", (6, 6), "2 snapshots: x, v, acc, rho, p, vol (sph/solver.py snapshot)"),
    ("host", "", "i32", (4, 0), "2 snapshots: phase, kind"),
    ("host", "st", "real", (4, 2), "2 snapshots: normal, curvature, area"),
    ("host", "st", "i32", (2, 0), "2 snapshots: has_normal"),
    ("host", "sf", "real", (6, 0), "2 snapshots: surfactant_mass, gamma, alpha"),
    ("host", "sb", "real", (4, 0), "2 snapshots: bulk_mass, bulk_concentration"),
    ("host", "", "f64", (1, 0), "snapshot order: argsort of pid (int64)"),
    ("host", "", "i32", (1, 0), "snapshot order: pid.to_numpy()"),
    ("host", "", "f64", (1, 1), "scene diagnostics at an output: masks, norms, sub-arrays (measured, roughly)"),
)


def bytes_per_particle(dim: int, precision: str, capacity: int, support_cells: float, surface_tension: bool,
                       surfactant: bool, soluble: bool = False) -> dict:
    """{"fields": bytes, "host": bytes} per particle from TABLE; support_cells = support / dx."""
    sizes = {"real": PRECISION_BYTES[precision], **UNIT_BYTES}
    on = {"": True, "st": surface_tension, "sf": surfactant, "sb": soluble}
    out = {"fields": 0.0, "host": 0.0}
    for memory, when, unit, count, _ in TABLE:
        if not on[when]:
            continue
        if count == "capacity":
            number = capacity
        elif count == "cells":
            number = 2 * 2 * (CELLS_PER_SUPPORT / support_cells) ** dim
        else:
            number = count[0] + count[1] * dim
        out[memory] += number * sizes[unit]
    return out


@dataclass(frozen=True)
class Estimate:
    particles: int
    fields: float  # bytes of Taichi fields (device memory on cuda/vulkan)
    host: float  # bytes of numpy arrays, plus PROCESS_BYTES

    def needed(self, arch: str = "cpu") -> float:
        """What has to fit in host memory with this backend."""
        return self.host + (0.0 if arch in DEVICE_ARCHS else self.fields)


def estimate(scene, values: dict, dim: int, res: float, precision: str = "f64") -> Estimate:
    """The particle count and memory of a run, from the scene's geometry (nothing is built)."""
    n = scene.estimate_particles(values, dim, res)
    dx = 1.0 / res
    support = support_in_dx(values) * dx  # as numerics.derive
    per = bytes_per_particle(dim, precision, row_capacity(dim, support, dx), support / dx,
                             *scene.interface_options(values))
    return Estimate(n, n * per["fields"], n * per["host"] + PROCESS_BYTES)


def _read_int(path: str) -> int | None:
    try:
        with open(path) as f:
            return int(f.read().split()[0])
    except (OSError, ValueError, IndexError):  # missing, "max", empty
        return None


def _inactive_file(path: str, key: str) -> int:
    """Reclaimable page cache from a cgroup memory.stat."""
    try:
        with open(path) as f:
            for line in f:
                name, _, value = line.partition(" ")
                if name == key:
                    return int(value)
    except (OSError, ValueError):
        pass
    return 0


def cgroup_headroom() -> int | None:
    """Bytes the process's cgroup may still use (limit - usage + inactive page cache), None without a limit."""
    v2, v1 = "/sys/fs/cgroup", "/sys/fs/cgroup/memory"
    for limit_file, usage_file, stat_key, base in (("memory.max", "memory.current", "inactive_file", v2),
                                                   ("memory.limit_in_bytes", "memory.usage_in_bytes",
                                                    "total_inactive_file", v1)):
        limit = _read_int(f"{base}/{limit_file}")
        usage = _read_int(f"{base}/{usage_file}")
        if limit is not None and usage is not None and limit < 2**60:  # v1 writes ~2^63 for "no limit"
            return max(0, limit - usage + _inactive_file(f"{base}/memory.stat", stat_key))
    return None


def available_bytes() -> int | None:
    """Host memory available to a new allocation, None if it cannot be read."""
    avail = None
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    avail = int(line.split()[1]) * 1024
                    break
    except (OSError, ValueError, IndexError):
        pass
    if avail is None:
        try:
            avail = os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
        except (AttributeError, ValueError, OSError):
            return None
    headroom = cgroup_headroom()
    return avail if headroom is None else min(avail, headroom)


def format_bytes(n: float) -> str:
    """Decimal units with one decimal: 2.1 TB, 22.9 GB, 512.0 MB."""
    for unit, scale in (("TB", 1e12), ("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if n >= scale:
            return f"{n / scale:.1f} {unit}"
    return f"{n:.0f} B"


def format_count(n: int) -> str:
    """8.2e9 rather than 8200000000 (or 8.2e+09); small counts in full."""
    if n < 1e6:
        return str(n)
    exp = int(math.floor(math.log10(n)))
    mantissa = round(n / 10**exp, 1)
    if mantissa >= 10:
        mantissa, exp = mantissa / 10, exp + 1
    return f"{mantissa:.1f}e{exp}"


def check_memory(scene, values: dict, dim: int, res: float, arch: str = "cpu", precision: str = "f64",
                 available: int | None = None) -> Estimate:
    """Raise InputError when the run's estimate exceeds LIMIT of the available host memory (available: bytes,
    read from the system when None). Returns the estimate."""
    est = estimate(scene, values, dim, res, precision)
    available = available_bytes() if available is None else available
    needed = est.needed(arch)
    if available is not None and needed > LIMIT * available:
        where = (f"of host memory ({format_count(est.particles)} particles; the {arch} device memory is not "
                 "checked)") if arch in DEVICE_ARCHS else f"({format_count(est.particles)} particles)"
        raise InputError(f"--res {res} in {dim}D needs about {format_bytes(needed)} {where} but "
                         f"{format_bytes(available)} of memory is available: lower --res or the box size")
    return est
