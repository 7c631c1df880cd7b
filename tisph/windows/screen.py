"""What a live window draws, gathered on the device: screen positions and colours of the particles, and the
drop's shape, straight from the solver's fields (no snapshot, no argsort, no copy of the full state).

Colours: walls grey, the two phases in flat colours, interface particles (those with a normal) by their
surfactant concentration Gamma over a fixed range [0, top] through a 256-entry colour table (values above top
show in the top colour), or dark without surfactant. 2D: positions in window coordinates [0, 1]^2; 3D: world
positions, with particles the view hides moved behind the camera's far plane. The shape: D (docs/equations.md
D) from the volume-weighted x-z second moments of the drop phase about a centroid carried from the last call
(minimum image on the periodic x axis), the same quantity as diagnostics.deformation, in one reduction.
"""
import numpy as np
import taichi as ti

from tisph.analysis import diagnostics
from tisph.model.setup import DROP, FLUID, WALL

PHASE_RGB = ((0.62, 0.75, 0.88), (0.85, 0.33, 0.2))  # as render.PHASE_COLOURS
WALL_RGB, RIM_RGB = (0.35, 0.35, 0.35), (0.1, 0.1, 0.1)
HIDDEN = 1e6  # a 3D position far outside every box: GGUI draws it out of view


def colour_table(name: str = "viridis", n: int = 256) -> np.ndarray:
    """(n, 3) float32 RGB of a matplotlib colour map."""
    from matplotlib import colormaps

    return colormaps[name](np.linspace(0.0, 1.0, n))[:, :3].astype(np.float32)


def pack_rgb(rgb) -> int:
    r, g, b = (int(round(255 * c)) for c in rgb)
    return (r << 16) | (g << 8) | b


def packed_table(table: np.ndarray) -> np.ndarray:
    """A colour table as 0xRRGGBB uint32 (ti.GUI's colours)."""
    return np.array([pack_rgb(c) for c in table], dtype=np.uint32)


PACKED = {"rim": pack_rgb(RIM_RGB), "wall": pack_rgb(WALL_RGB), "bulk": pack_rgb(PHASE_RGB[0]),
          "drop": pack_rgb(PHASE_RGB[1])}


@ti.data_oriented
class Screen:
    def __init__(self, sim, cmap: str = "viridis"):
        self.s, self.dim = sim, sim.dim
        table = colour_table(cmap)
        self.table = ti.Vector.field(3, ti.f32, len(table))
        self.table.from_numpy(table)
        self.packed_table = packed_table(table)
        self.packed = ti.field(ti.u32, len(table))
        self.packed.from_numpy(self.packed_table)
        n = sim.n
        self.pos = ti.Vector.field(sim.dim, ti.f32, n)
        self.rgb = ti.field(ti.u32, n) if sim.dim == 2 else ti.Vector.field(3, ti.f32, n)
        self.moments = ti.field(ti.f64, 6)
        self.centre = np.array([0.0, 0.0])  # x, z of the drop centroid (the scenes centre the drop at 0)
        self.has_gamma = sim.surfactant is not None
        self.has_interface = sim.interface is not None

    @ti.func
    def colour_index(self, i, top: ti.f32) -> ti.i32:
        """-1 for no Gamma colour, else the table index of Gamma_i in [0, top]."""
        index = -1
        if ti.static(self.has_interface):
            if self.s.interface.has_normal[i] == 1 and self.s.kind[i] == FLUID:
                index = 256  # interface without surfactant
                if ti.static(self.has_gamma):
                    g = ti.cast(self.s.surfactant.gamma[i], ti.f32) / top
                    index = ti.cast(ti.max(0.0, ti.min(g, 1.0)) * 255.0, ti.i32)
        return index

    @ti.kernel
    def paint_2d(self, lo_x: ti.f32, lo_z: ti.f32, scale_x: ti.f32, scale_z: ti.f32, offset_z: ti.f32, top: ti.f32):
        """pos = ((x - lo) scale + (0, offset)); rgb packed 0xRRGGBB."""
        s = self.s
        for i in range(s.n):
            p = s.x[i]
            self.pos[i] = ti.Vector([(ti.cast(p[0], ti.f32) - lo_x) * scale_x,
                                     (ti.cast(p[1], ti.f32) - lo_z) * scale_z + offset_z])
            k = self.colour_index(i, top)
            colour = ti.u32(0)
            if k >= 0 and k < 256:
                colour = self.packed[k]
            elif k == 256:
                colour = ti.u32(PACKED["rim"])
            elif s.kind[i] == WALL:
                colour = ti.u32(PACKED["wall"])
            elif s.phase[i] == DROP:
                colour = ti.u32(PACKED["drop"])
            else:
                colour = ti.u32(PACKED["bulk"])
            self.rgb[i] = colour

    @ti.kernel
    def paint_3d(self, top: ti.f32, cut_y: ti.f32, show_bulk: ti.i32):
        """World positions and RGB; hidden: walls, the bulk unless show_bulk, and every particle at y < cut_y
        (a cut through the drop that opens it to the camera)."""
        s = self.s
        for i in range(s.n):
            p = ti.cast(s.x[i], ti.f32)
            k = self.colour_index(i, top)
            colour = ti.Vector(PHASE_RGB[1], ti.f32)
            visible = p[1] >= cut_y
            if k >= 0 and k < 256:
                colour = self.table[k]
            elif k == 256:
                colour = ti.Vector(RIM_RGB, ti.f32)
            elif s.kind[i] == WALL:
                visible = False
            elif s.phase[i] != DROP:
                colour = ti.Vector(PHASE_RGB[0], ti.f32)
                visible = visible and show_bulk == 1
            self.pos[i] = p if visible else ti.Vector([HIDDEN, HIDDEN, HIDDEN], ti.f32)
            self.rgb[i] = colour

    @ti.kernel
    def _moments(self, cx: ti.f64, cz: ti.f64):
        s, nb, last = self.s, self.s.grid, self.dim - 1
        for k in range(6):
            self.moments[k] = 0.0
        for i in range(s.n):
            if s.kind[i] == FLUID and s.phase[i] == DROP:
                r = ti.cast(s.x[i], ti.f64)  # in f64 also in f32 runs (the sums are f64)
                r[0] -= cx
                r[last] -= cz
                r = nb.wrap_delta(r)  # the x-z offset from the centroid, minimum image
                v, rx, rz = ti.cast(s.vol[i], ti.f64), r[0], r[last]
                self.moments[0] += v
                self.moments[1] += v * rx
                self.moments[2] += v * rz
                self.moments[3] += v * rx * rx
                self.moments[4] += v * rz * rz
                self.moments[5] += v * rx * rz

    def shape(self) -> float:
        """D of the drop now (0 without a drop phase)."""
        self._moments(float(self.centre[0]), float(self.centre[1]))
        v, mx, mz, xx, zz, xz = self.moments.to_numpy()
        if v <= 0:
            return 0.0
        mean = np.array([mx, mz]) / v
        gyration = np.array([[xx, xz], [xz, zz]]) / v - np.outer(mean, mean)
        self.centre = self.centre + mean
        return diagnostics.shape_of_gyration(gyration, self.dim)["D"]
