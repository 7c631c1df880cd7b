"""Cell-grid neighbour search: particles sorted by cell every step, neighbour lists built once per step.

- Counting sort by cell, every pass parallel (no serial loop over particles or cells: a GPU would run it
  on one thread): atomic count per cell; a two-level exclusive prefix sum (blocks of ~sqrt(n_cells) cells
  scanned in parallel, then each block's offset summed from the block totals); an atomic scatter into the
  cell's slots; then each particle's rank inside its cell by memory index, which puts it where a serial
  stable scatter would. Memory order follows space, so neighbour loops stay cache-friendly, and it is
  deterministic (bitwise --resume).
- Cells are a third of a support wide (CELLS_PER_SUPPORT = 3): a particle scans the 7^d cells within one
  support, (7/3)^3 = 12.7 supports^3 of candidates in 3D instead of 27 with support-wide cells (halves: 15.6;
  quarters cost more in loop overhead than they save; measured on the 3D shear drop).
- Neighbour lists: one row per particle, entries encode (j, image). Image 0 is j itself (periodic axes by
  minimum image); images 1 and 2 are j mirrored in the lower / upper symmetry plane of the mirror axis
  (paper IV.A: symmetric planes in y). The row capacity is derived from the lattice neighbour count with a
  factor of two; a row that would overflow stops the run loudly (`NeighbourOverflow`), it never drops one.
- The same pass sums the kernel over each fluid particle's list, sum_j W_ij + W(0) (the number density of
  (P7) in tisph/sph/fluid.py), when the grid is given the kernel: the candidates' distances are at hand there. Given
  a colour field (the phase), it also compacts the fluid particles that have a fluid neighbour of another
  colour into `near` (the only ones with a nonzero colour gradient, tisph/sph/interface.py). What the scan
  asks of a candidate (a wall? which colour?) is one i32 per particle, `tag`, written at the start of the
  pass: one load a pair instead of three (kind, colour of j and of i), 10 % of the build on the 3D drop.
- Measured and not kept: a scan of only the cells that meet the support (a third fewer candidates in 3D) made
  the build 35 % slower (the per-column bounds cost more than the candidates they save); a pass over the
  stored lists costs 0.66 bare density passes (one thread, 3D drop): with a 10 % skin (a third more entries in
  every pair pass) and a rebuild every few steps, Verlet lists would cost about what the build does now.
"""

import math

import numpy as np
import taichi as ti

from tisph.model.grid import CELLS_PER_SUPPORT, grid_layout, row_capacity
from tisph.model.setup import WALL


class NeighbourOverflow(RuntimeError):
    """A particle has more neighbours than the list capacity (the flow compressed far beyond 1 %)."""


@ti.data_oriented
class NeighbourGrid:
    def __init__(self, dim, n, lo, hi, axes, support, wall_thickness, dx, x, kind, kernel=None, colour=None):
        self.dim, self.n, self.axes, self.support = dim, n, tuple(axes), support
        self.x, self.kind, self.kernel, self.colour = x, kind, kernel, colour
        self.sums_kernel, self.finds_near = kernel is not None, colour is not None
        self.lo, self.hi = [float(v) for v in lo], [float(v) for v in hi]
        self.length = [h - l for l, h in zip(self.lo, self.hi)]
        self.periodic = tuple(m == "periodic" for m in axes)
        mirrors = [a for a, m in enumerate(axes) if m == "mirror"]
        self.mirror_axis = mirrors[0] if mirrors else -1
        assert len(mirrors) <= 1, "at most one mirror axis is supported"
        self.origin, self.ncell, self.cell_size = grid_layout(lo, hi, axes, support, wall_thickness)
        self.n_cells = int(np.prod(self.ncell))
        self.capacity = row_capacity(dim, support, dx)
        self.cell_of = ti.field(ti.i32, n)
        self.cell_count = ti.field(ti.i32, self.n_cells)
        self.cell_start = ti.field(ti.i32, self.n_cells + 1)
        self.block = max(1, math.isqrt(self.n_cells - 1) + 1)  # cells per prefix-sum block
        self.n_blocks = -(-self.n_cells // self.block)
        self.block_total = ti.field(ti.i32, self.n_blocks)
        self.block_offset = ti.field(ti.i32, self.n_blocks)
        self.perm = ti.field(ti.i32, n)
        self.unranked = ti.field(ti.i32, n)  # a cell's particles in atomic (arbitrary) order
        self.count = ti.field(ti.i32, n)
        self.entries = ti.field(ti.i32, (n, self.capacity))
        self.max_count = ti.field(ti.i32, ())
        self.kernel_sum = ti.field(x.dtype, n) if kernel is not None else None  # W(0) + sum_j W_ij (fluid)
        self.near = ti.field(ti.i32, n) if colour is not None else None  # compacted: another colour in reach
        self.tag = ti.field(ti.i32, n)  # -1 for a wall particle, else its colour (0 without one): one load a pair
        self.n_near = ti.field(ti.i32, ())
        self.sorted_fields = []  # (field, scratch) pairs permuted together with the positions

    def register(self, *fields):
        """Fields to keep in cell order with the particles (positions are registered by the solver)."""
        for f in fields:
            scratch = ti.field(f.dtype, f.shape) if not hasattr(f, "n") else ti.Vector.field(f.n, f.dtype, f.shape)
            self.sorted_fields.append((f, scratch))

    # ---- geometry ------------------------------------------------------------------------------
    @ti.func
    def image(self, p, img: ti.i32):
        """Position p mirrored in the lower (img 1) or upper (img 2) plane of the mirror axis."""
        q = p
        if ti.static(self.mirror_axis >= 0):
            a = ti.static(self.mirror_axis)
            if img == 1:
                q[a] = 2.0 * self.lo[a] - p[a]
            elif img == 2:
                q[a] = 2.0 * self.hi[a] - p[a]
        return q

    @ti.func
    def reflect(self, vec, img: ti.i32):
        """A vector (velocity, normal) of a mirrored particle."""
        w = vec
        if ti.static(self.mirror_axis >= 0):
            if img != 0:
                w[ti.static(self.mirror_axis)] = -vec[ti.static(self.mirror_axis)]
        return w

    @ti.func
    def through_plane(self, a, b, plane):
        """The mirror-axis component of x_i - image(x_j) for coordinates a, b: a + b - 2P, computed from
        (min, max) of the two, so that it is the same to the bit from both ends of the pair whatever order
        Taichi's fast math evaluates the sum in (x_i - (2P - x_j) and (a + b) - 2P are not)."""
        return (ti.min(a, b) + ti.max(a, b)) - 2.0 * plane

    @ti.func
    def wrap_delta(self, r):
        """Minimum-image displacement on periodic axes (|r| < L/2 after the wrap: positions are in the box)."""
        for a in ti.static(range(self.dim)):
            if ti.static(self.periodic[a]):
                if r[a] > 0.5 * self.length[a]:
                    r[a] -= self.length[a]
                elif r[a] < -0.5 * self.length[a]:
                    r[a] += self.length[a]
        return r

    @ti.func
    def pair(self, i, k):
        """The k-th neighbour of i: (j, image, r_ij = x_i - x_j' with x_j' the image of x_j). Across a plane
        P the mirror component is through_plane's, as in the list build: W_ij = W_ji and r_ji = -r_ij
        (mirrored) to the bit, whatever the plane."""
        code = self.entries[i, k]
        j, img = code >> 2, code & 3
        r = self.wrap_delta(self.x[i] - self.x[j])
        if ti.static(self.mirror_axis >= 0):
            if img != 0:
                m = ti.static(self.mirror_axis)
                r[m] = self.through_plane(self.x[i][m], self.x[j][m], self.lo[m] if img == 1 else self.hi[m])
        return j, img, r

    @ti.func
    def cell_coord(self, p):
        """Integer cell coordinates of p; a non-finite or far-off coordinate (a blown-up particle, which the
        solver's check reports after the step) goes to cell 0: a float-to-int cast of NaN is undefined and
        indexed memory far outside the grid (a segmentation fault instead of exit 3). On a periodic axis the
        coordinate is clamped into [0, ncell - 1]: positions there are wrapped into [lo, hi), but for x an ulp
        below hi the quotient rounds up to ncell; that particle is in the last cell, and binned anywhere else
        (a modulo puts it in cell 0, next to lo) its neighbours' scans would shift it by the wrong period and
        miss it."""
        c = ti.Vector([0] * self.dim)
        for a in ti.static(range(self.dim)):
            q = (p[a] - self.origin[a]) / self.cell_size[a]
            if not abs(q) < 1e9:  # NaN compares false
                q = 0.0
            c[a] = ti.cast(ti.floor(q), ti.i32)
            if ti.static(self.periodic[a]):
                c[a] = ti.min(ti.max(c[a], 0), self.ncell[a] - 1)
        return c

    @ti.func
    def linear(self, c):
        idx = 0
        for a in ti.static(range(self.dim)):
            idx = idx * self.ncell[a] + c[a]
        return idx

    # ---- sorting -------------------------------------------------------------------------------
    @ti.kernel
    def _bin(self):
        self.bin_pass()

    @ti.func
    def bin_pass(self):
        for c in self.cell_count:
            self.cell_count[c] = 0
        for i in range(self.n):
            c = self.cell_coord(self.x[i])  # periodic axes: in [0, ncell - 1] already
            for a in ti.static(range(self.dim)):
                if ti.static(not self.periodic[a]):  # a particle outside the padded grid (a failing run) goes
                    c[a] = ti.min(ti.max(c[a], 0), self.ncell[a] - 1)  # to the nearest cell
            lin = self.linear(c)
            self.cell_of[i] = lin
            ti.atomic_add(self.cell_count[lin], 1)
        for b in range(self.n_blocks):  # exclusive prefix sum inside each block of cells
            total = 0
            for c in range(b * self.block, ti.min((b + 1) * self.block, self.n_cells)):
                self.cell_start[c] = total
                total += self.cell_count[c]
            self.block_total[b] = total
        for b in range(self.n_blocks):  # a block's offset: the totals of the blocks before it
            offset = 0
            for e in range(b):
                offset += self.block_total[e]
            self.block_offset[b] = offset
        for c in range(self.n_cells):
            self.cell_start[c] += self.block_offset[c // self.block]
            if c == self.n_cells - 1:
                self.cell_start[self.n_cells] = self.cell_start[c] + self.cell_count[c]
            self.cell_count[c] = 0
        for i in range(self.n):  # atomic scatter: each cell's slots filled in arbitrary order
            lin = self.cell_of[i]
            self.unranked[self.cell_start[lin] + ti.atomic_add(self.cell_count[lin], 1)] = i
        for i in range(self.n):  # rank by memory index inside the cell: the stable order, deterministic
            lin = self.cell_of[i]
            first, rank = self.cell_start[lin], 0
            for slot in range(first, self.cell_start[lin + 1]):
                if self.unranked[slot] < i:
                    rank += 1
            self.perm[first + rank] = i

    @ti.kernel
    def _permute(self):
        self.permute_pass()

    @ti.func
    def permute_pass(self):
        for i in range(self.n):  # one gather loop and one copy-back loop for all fields (two tasks, not 2 per field)
            src = self.perm[i]
            for f, scratch in ti.static(self.sorted_fields):
                scratch[i] = f[src]
        for i in range(self.n):
            for f, scratch in ti.static(self.sorted_fields):
                f[i] = scratch[i]

    def sort(self):
        """Reorder all registered particle fields by cell."""
        self._bin()
        self._permute()  # cell counts are unchanged, so cell_start now indexes the sorted slots

    # ---- neighbour lists -----------------------------------------------------------------------
    @ti.kernel
    def _build(self):
        self.build_pass()

    @ti.func
    def build_pass(self):
        self.max_count[None] = 0
        self.n_near[None] = 0
        for i in range(self.n):  # what the scan asks of a candidate, in one i32 (measured: 10 % of the build)
            tag = 0
            if ti.static(self.finds_near):
                tag = self.colour[i]
            if self.kind[i] == WALL:
                tag = -1
            self.tag[i] = tag
        for i in range(self.n):
            n_i, w_sum, other = 0, 0.0, 0
            wall_i = self.kind[i] == WALL
            for img in range(3 if ti.static(self.mirror_axis >= 0) else 1):  # runtime loops: compact kernels
                p = self.image(self.x[i], img)  # |x_i - image(x_j)| = |image(x_i) - x_j|
                near = True
                if ti.static(self.mirror_axis >= 0):
                    near = img == 0 or abs(p[self.mirror_axis] - self.x[i][self.mirror_axis]) < 2.0 * self.support
                if near:
                    n_i, w_sum, other = self._scan(i, p, img, n_i, w_sum, other)
            self.count[i] = ti.min(n_i, self.capacity)
            if ti.static(self.sums_kernel):
                if not wall_i:
                    self.kernel_sum[i] = self.kernel.w(0.0) + w_sum
            if ti.static(self.finds_near):
                if other > 0 and not wall_i:
                    self.near[ti.atomic_add(self.n_near[None], 1)] = i
            if n_i > self.max_count[None]:  # a plain read first: the atomic is rare, no cache-line ping-pong
                ti.atomic_max(self.max_count[None], n_i)

    @ti.func
    def _scan(self, i, p, img, n_i, w_sum, other):
        """Append the neighbours of p (x_i or its image img) to row i, in cell order then slot order; add
        their kernel values to w_sum (when the grid has the kernel) and count in `other` the fluid ones of
        another colour (when it has the colour).

        The cells within reach along the last axis are adjacent in the sorted order, so each column of them
        is scanned as one slot range (same candidates, same order, a seventh of the loops); on a periodic
        last axis a column that wraps is two ranges, one per period. The cell offsets are runtime loops (not
        unrolled): the kernel compiles several times faster.
        """
        reach = ti.static(CELLS_PER_SUPPORT)
        base = self.cell_coord(p)
        last = ti.static(self.dim - 1)
        m = ti.static(max(self.mirror_axis, 0))
        plane = self.lo[m] if img == 1 else self.hi[m]  # the image's plane
        x_im = self.x[i][m]
        tag_i = self.tag[i]
        n_last = ti.static(self.ncell[last])
        wraps = ti.static(self.periodic[last])
        for off in ti.grouped(ti.ndrange(*([(-reach, reach + 1)] * last))):
            c = ti.Vector([0] * self.dim)
            shift = ti.Vector.zero(self.x.dtype, self.dim)  # a period where the column wraps: the minimum image
            # is (p - x_j) + shift; rounded the same way from both ends of a pair, so the lists stay symmetric
            valid = True
            for a in ti.static(range(last)):
                c[a] = base[a] + off[a]
                if ti.static(self.periodic[a]):
                    if c[a] < 0:
                        c[a] += self.ncell[a]
                        shift[a] = self.length[a]
                    elif c[a] >= self.ncell[a]:
                        c[a] -= self.ncell[a]
                        shift[a] = -self.length[a]
                elif c[a] < 0 or c[a] >= self.ncell[a]:
                    valid = False
            for period in ti.static((-1, 0, 1) if wraps else (0,)):  # unrolled: no loop in the common case
                lo_c = ti.max(base[last] - reach, period * n_last)  # unwrapped cell indices along the last axis
                hi_c = ti.min(base[last] + reach, (period + 1) * n_last - 1)
                if valid and lo_c <= hi_c:
                    c[last] = lo_c - period * n_last
                    first = self.cell_start[self.linear(c)]
                    c[last] = hi_c - period * n_last
                    stop = self.cell_start[self.linear(c) + 1]
                    if ti.static(wraps):
                        shift[last] = -period * self.length[last]
                    for j in range(first, stop):  # particles are sorted: these slots are the cells' particles
                        x_j = self.x[j]
                        r = p - x_j  # distance first: most candidates end here
                        for a in ti.static(range(self.dim)):
                            if ti.static(self.periodic[a]):
                                r[a] += shift[a]
                        if ti.static(self.mirror_axis >= 0):
                            if img != 0:  # the same rounding from both ends of the pair, as in pair()
                                r[m] = self.through_plane(x_im, x_j[m], plane)
                        if r.norm_sqr() < self.support * self.support:
                            tag_j = self.tag[j]
                            if (img != 0 or j != i) and not (tag_i < 0 and tag_j < 0):  # no wall-wall pairs
                                if n_i < self.capacity:
                                    self.entries[i, n_i] = (j << 2) | img
                                n_i += 1
                                if ti.static(self.sums_kernel):
                                    w_sum += self.kernel.w(r.norm())
                                if ti.static(self.finds_near):
                                    if tag_j >= 0 and tag_j != tag_i:
                                        other += 1
        return n_i, w_sum, other

    def build(self):
        self._build()
        return self.check_capacity(int(self.max_count[None]))

    def check_capacity(self, worst: int) -> int:
        """NeighbourOverflow if the largest neighbour count of the last build exceeds the list capacity."""
        if worst > self.capacity:
            raise NeighbourOverflow(
                f"a particle has {worst} neighbours, above the list capacity {self.capacity}: "
                "the flow compressed far beyond the 1 % the sound speed allows (numerical failure)"
            )
        return worst
