"""Neighbour search (tisph/sph/neighbors.py) against numpy brute force on random particles.

A pair (i, j, image) is expected iff |x_i - x_j'| < support, where x_j' is x_j itself (image 0, minimum
image on periodic axes, j != i) or x_j mirrored in the lower (image 1) / upper (image 2) plane of the
mirror axis (j == i included: a particle near a plane sees its own mirror image). Wall-wall pairs are
never listed.
"""
import numpy as np
import pytest
import taichi as ti

from tisph.model.setup import FLUID, WALL
from tisph.sph.neighbors import NeighbourGrid


def brute_force(x, kind, lo, hi, axes, support):
    n, dim = x.shape
    length = hi - lo
    pairs = set()
    images = [0] + ([1, 2] if "mirror" in axes else [])
    mirror = axes.index("mirror") if "mirror" in axes else None
    for img in images:
        xj = x.copy()
        if img == 1:
            xj[:, mirror] = 2 * lo[mirror] - x[:, mirror]
        elif img == 2:
            xj[:, mirror] = 2 * hi[mirror] - x[:, mirror]
        r = x[:, None, :] - xj[None, :, :]
        for a, mode in enumerate(axes):
            if mode == "periodic":
                r[..., a] -= length[a] * np.round(r[..., a] / length[a])
        near = np.einsum("ijd,ijd->ij", r, r) < support**2
        if img == 0:
            np.fill_diagonal(near, False)
        near &= ~((kind[:, None] == WALL) & (kind[None, :] == WALL))
        pairs |= {(i, j, img) for i, j in zip(*np.nonzero(near))}
    return pairs


def grid_pairs(x_np, kind_np, lo, hi, axes, support, dx, wall_thickness=0.0):
    """(pid_i, pid_j, image) of the Taichi neighbour lists, in original particle ids."""
    n, dim = x_np.shape
    x, kind, pid = ti.Vector.field(dim, ti.f64, n), ti.field(ti.i32, n), ti.field(ti.i32, n)
    x.from_numpy(x_np)
    kind.from_numpy(kind_np.astype(np.int32))
    pid.from_numpy(np.arange(n, dtype=np.int32))
    grid = NeighbourGrid(dim, n, lo, hi, axes, support, wall_thickness, dx, x, kind)
    grid.register(x, kind, pid)
    grid.sort()
    grid.build()
    count, entries, ids = grid.count.to_numpy(), grid.entries.to_numpy(), pid.to_numpy()
    np.testing.assert_array_equal(x.to_numpy(), x_np[ids])  # positions travelled with their ids
    pairs = set()
    for i in range(n):
        for code in entries[i, : count[i]]:
            pairs.add((ids[i], ids[code >> 2], code & 3))
    assert len(pairs) == count.sum(), "a pair is listed twice"
    return pairs


CASES = {
    "2d-periodic": (2, ("periodic", "periodic"), (1.0, 0.8)),
    "2d-mirror": (2, ("periodic", "mirror"), (1.0, 0.5)),
    "3d-periodic": (3, ("periodic", "periodic", "periodic"), (1.0, 0.9, 0.8)),
    "3d-mirror": (3, ("periodic", "mirror", "periodic"), (0.8, 0.3, 0.9)),
}


# (3d-periodic at h = 1.5 dx would need 4x the particles to keep 3 supports per periodic length)
PARAMS = [(case, h) for case in CASES for h in (1.0, 1.5) if (case, h) != ("3d-periodic", 1.5)]


@pytest.mark.parametrize("case, h_factor", PARAMS)
def test_neighbour_lists_equal_brute_force(ti_cpu, case, h_factor):
    dim, axes, lengths = CASES[case]
    rng = np.random.default_rng(7)
    lo = np.array([-0.3] * dim)[:dim]
    hi = lo + np.array(lengths)
    n = 500 if dim == 2 else 1500
    dx = (np.prod(lengths) / n) ** (1 / dim)
    support = 3.0 * h_factor * dx
    assert all(m != "periodic" or L >= 3 * support for m, L in zip(axes, lengths))
    x = lo + rng.uniform(0.0, 1.0, (n, dim)) * (hi - lo)
    kind = np.full(n, FLUID)
    got = grid_pairs(x, kind, lo, hi, axes, support, dx)
    want = brute_force(x, kind, lo, hi, axes, support)
    assert len(want) > 10 * n  # the test is not vacuous
    assert got == want, f"missing {sorted(want - got)[:5]}, extra {sorted(got - want)[:5]}"
    if "mirror" in axes:
        assert any(img != 0 for _, _, img in want)


@pytest.mark.parametrize("dim", [2, 3])
def test_particles_just_below_the_periodic_end_are_found(ti_cpu, dim):
    """A particle a few ulps below the upper end hi of a periodic axis (where the shear box's wrap leaves it)
    whose cell coordinate (x - origin) / size rounds up to ncell: it is in the last cell, and every neighbour
    lists it (binned into cell 0 by a modulo, it was missed from both sides: its neighbours then lost up to
    11 % of their density for one step, the Couette start-up at dt = 0.00125)."""
    rng = np.random.default_rng(5)
    lo, hi = np.full(dim, -0.5), np.full(dim, 0.5)
    n = 400 if dim == 2 else 1500
    dx = (1.0 / n) ** (1 / dim)
    support = 3.0 * dx
    x = lo + rng.uniform(0.0, 1.0, (n, dim))
    x[:20, 0] = np.nextafter(hi[0], lo[0])  # 0.49999999999999994: (x + 0.5) / 0.1 rounds to 10.0 at dx = 0.1
    x[20:40, 0] = np.nextafter(np.nextafter(hi[0], lo[0]), lo[0])
    axes = ("periodic",) * dim
    kind = np.full(n, FLUID)
    got = grid_pairs(x, kind, lo, hi, axes, support, dx)
    want = brute_force(x, kind, lo, hi, axes, support)
    assert any(i < 20 for i, _, _ in want)
    assert got == want, f"missing {sorted(want - got)[:5]}, extra {sorted(got - want)[:5]}"


@pytest.mark.parametrize("dim", [2, 3])
def test_walls_list_fluid_only(ti_cpu, dim):
    """Wall particles in the padded z layers: fluid-wall pairs are listed both ways, wall-wall never."""
    rng = np.random.default_rng(3)
    axes = ("periodic",) * (dim - 1) + ("wall",)
    lo, hi = np.zeros(dim), np.array([1.0] * (dim - 1) + [0.6])
    n_fluid = 300 if dim == 2 else 900
    dx = (np.prod(hi - lo) / n_fluid) ** (1 / dim)
    support, thickness = 3 * dx, 3 * dx
    fluid = lo + rng.uniform(0, 1, (n_fluid, dim)) * (hi - lo)
    wall = lo + rng.uniform(0, 1, (n_fluid // 2, dim)) * (hi - lo)
    wall[:, -1] = np.where(rng.uniform(size=len(wall)) < 0.5, lo[-1] - thickness, hi[-1]) \
        + rng.uniform(0, thickness, len(wall))
    x = np.concatenate([fluid, wall])
    kind = np.r_[np.full(n_fluid, FLUID), np.full(len(wall), WALL)]
    got = grid_pairs(x, kind, lo, hi, axes, support, dx, wall_thickness=thickness)
    want = brute_force(x, kind, lo, hi, axes, support)
    assert any(kind[i] == WALL for i, _, _ in want)
    assert got == want


@pytest.mark.parametrize("dim, axes", [(2, ("periodic", "periodic")), (3, ("periodic", "mirror", "periodic"))])
def test_lists_are_symmetric_on_a_lattice(ti_cpu, dim, axes):
    """A cell-centred lattice at h = dx has pairs at exactly the support 3dx, also across the periodic
    boundary and through the mirror planes, where rounding decides. The scan rounds a pair's distance the
    same way from both ends ((x_i - x_j) + period; through a plane, neighbors.through_plane), so (i, j, image)
    is listed iff (j, i, image) is: the pair terms then cancel exactly. Measured before that rounding: 80
    one-sided pairs in the 2D static drop's box."""
    n_side = 12 if dim == 2 else 9
    dx = 1.0 / n_side
    lo, hi = np.zeros(dim), np.ones(dim)
    axes_grid = np.meshgrid(*[lo[a] + dx * (np.arange(n_side) + 0.5) for a in range(dim)], indexing="ij")
    x = np.stack([g.ravel() for g in axes_grid], axis=1) - 0.3  # an offset box, so no coordinate is exact
    got = grid_pairs(x, np.full(len(x), FLUID), lo - 0.3, hi - 0.3, axes, 3.0 * dx, dx)
    at_support = brute_force(x, np.full(len(x), FLUID), lo - 0.3, hi - 0.3, axes, 3.0 * dx * (1 + 1e-9)) - \
        brute_force(x, np.full(len(x), FLUID), lo - 0.3, hi - 0.3, axes, 3.0 * dx * (1 - 1e-9))
    assert len(at_support) > 0  # the lattice has pairs at exactly the support: the test can fail
    one_sided = {(i, j, img) for i, j, img in got if (j, i, img) not in got}
    assert not one_sided, sorted(one_sided)[:5]


def pair_vectors(grid, n, dim):
    """r_ij of every list entry, as pair() computes it for the physics passes: (n, capacity, dim)."""
    out = ti.Vector.field(dim, ti.f64, (n, grid.capacity))

    @ti.kernel
    def fill():
        for i in range(n):
            for k in range(grid.count[i]):
                _, _, r = grid.pair(i, k)
                out[i, k] = r

    fill()
    return out.to_numpy()


def test_pair_vectors_are_antisymmetric_to_the_bit_across_mirror_planes(ti_cpu):
    """pair() gives r_ji = -r_ij for an ordinary pair and its mirror (the plane's component kept, the others
    negated) for an image pair, bit for bit, with planes at y = -0.3 and 0.4 (not exactly representable
    sums): then W_ij = W_ji and every pair term is conservative by construction. x_i - (2P - x_j), the form
    used before, and (x_i + x_j) - 2P both fail here (Taichi compiles with fast math, which may reassociate)."""
    rng = np.random.default_rng(11)
    dim, axes = 3, ("periodic", "mirror", "periodic")
    lo, hi = np.array([-0.3, -0.3, -0.3]), np.array([0.5, 0.4, 0.6])
    n = 1500
    dx = (np.prod(hi - lo) / n) ** (1 / dim)
    x_np = lo + rng.uniform(0.0, 1.0, (n, dim)) * (hi - lo)
    x, kind = ti.Vector.field(dim, ti.f64, n), ti.field(ti.i32, n)
    x.from_numpy(x_np)
    kind.from_numpy(np.zeros(n, np.int32))
    grid = NeighbourGrid(dim, n, lo, hi, axes, 3.0 * dx, 0.0, dx, x, kind)
    grid.register(x, kind)
    grid.sort()
    grid.build()
    r = pair_vectors(grid, n, dim)
    count, entries = grid.count.to_numpy(), grid.entries.to_numpy()
    where = {(i, code >> 2, code & 3): k for i in range(n) for k, code in enumerate(entries[i, :count[i]])}
    flip = {0: np.array([-1.0, -1.0, -1.0]), 1: np.array([-1.0, 1.0, -1.0]), 2: np.array([-1.0, 1.0, -1.0])}
    image_pairs = 0
    for (i, j, img), k in where.items():
        back = r[j, where[(j, i, img)]]
        assert np.array_equal(back, flip[img] * r[i, k]), (i, j, img, back - flip[img] * r[i, k])
        image_pairs += img != 0 and i != j
    assert image_pairs > 100  # pairs through both planes: the test can fail
