"""The cell grid's layout arithmetic, in plain Python: cells per support, the grid over the box, the
neighbour rows' capacity. The memory estimate uses it before any field exists; tisph/sph/neighbors.py builds
the grid."""
import math

CELLS_PER_SUPPORT = 3  # cells per kernel support along each axis


class DomainError(RuntimeError):
    """The box is too small for the kernel support on a periodic axis."""


def grid_layout(lo, hi, axes, support, wall_thickness):
    """Per axis: grid origin, number of cells and cell size (at least 1/CELLS_PER_SUPPORT of a support)."""
    origin, ncell, size = [], [], []
    for a, mode in enumerate(axes):
        pad = wall_thickness + support if mode == "wall" else 0.0
        start, length = lo[a] - pad, hi[a] - lo[a] + 2 * pad
        n = int(math.floor(length / support * CELLS_PER_SUPPORT + 1e-9))
        if mode == "periodic" and length < 3 * support * (1 - 1e-9):
            raise DomainError(
                f"box length {hi[a] - lo[a]:g} along axis {a} is below 3 kernel supports ({3 * support:g}): "
                "enlarge the box or refine the resolution"
            )
        n = max(n, 1)
        origin.append(start)
        ncell.append(n)
        size.append(length / n)
    return origin, ncell, size


def row_capacity(dim: int, support: float, dx: float) -> int:
    """Twice the number of lattice sites inside the kernel support, plus a margin."""
    r = support / dx
    sites = math.pi * r**2 if dim == 2 else 4.0 / 3.0 * math.pi * r**3
    return int(2.0 * sites) + 16
