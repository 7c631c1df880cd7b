"""3D frames from snapshots (numpy arrays), never from the solver: pyvista offscreen (EGL) plus matplotlib (Agg).

A frame (FRAME_PX) has three panels:

- left, large: the drop surface as in the paper's Fig. 5. The colour field c (1 on drop particles, 0 elsewhere)
  is SPH-interpolated (Shepard-normalised Wendland C2 kernel, support KERNEL_SUPPORT dx) onto a uniform grid of
  spacing GRID_SPACING dx over the drop's bounding box plus a margin, and contoured at c = 1/2. The grid sums
  are done without a neighbour search: particle volumes are deposited on the grid nodes (cloud in cell) and
  convolved with the kernel by FFT, so 10^5 particles take well under a second. The surface is coloured by the
  surfactant concentration Gamma, interpolated the same way from the interface particles (a Gamma-weighted
  Shepard average), with a colour bar; a clean drop is drawn in the drop colour.
- top right: the particles of the drop's half y >= y_c (cut open at the centre plane, bulk and walls hidden):
  interface particles coloured by Gamma, the others in the phase colours.
- bottom right: the x-z slice |y - y_c| < dx with velocity arrows coloured by their magnitude (Figs. 3, 6).

The camera looks at the drop obliquely, mostly along +y from above, so the x-z deformation and the tilt show.
A half box (scene parameter half_y: only y >= 0 simulated) is mirrored in y = 0 first.
"""
from __future__ import annotations

import os

os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")

import numpy as np  # noqa: E402
from matplotlib import cm, colors  # noqa: E402
from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from tisph.model.setup import DROP, FLUID  # noqa: E402
from tisph.output import render  # noqa: E402  (sets the Agg backend)

FRAME_PX = (1280, 720)  # width, height: multiples of 16, as video encoders want
SURFACE_PX = (720, 672)  # left panel, below the title line
PARTICLES_PX = (560, 336)  # top right
TITLE_PX = 48  # the title line's height
DPI = 100
GRID_SPACING = 0.5  # grid spacing in units of dx
KERNEL_SUPPORT = 2.5  # kernel support radius for c, in units of dx
GAMMA_SUPPORT = 3.0  # kernel support radius for Gamma, in units of dx
ISO = 0.5
VIEW_DIRECTION = np.array([0.45, -1.0, 0.55])  # from the drop towards the camera
PARTICLE_FILL = 0.7  # the particle view is zoomed out a little: the interface band lies outside c = 1/2
POINT_SCALE = 0.75  # sphere diameter in dx
VIEW_ANGLE = 30.0  # degrees (vertical)
VIEW_FILL = 0.8  # the drop fills this fraction of the view's height or width
VELOCITY_CMAP = "plasma"
BACKGROUND = "white"
VECTOR_KEYS = ("x", "v", "normal", "acc")  # arrays whose y component flips in a mirror


# ---- data ---------------------------------------------------------------------------------------------
def is_half_y(snap: dict, half_y=None) -> bool:
    """Whether the snapshot is a half box y >= 0 to mirror: half_y when given, else no fluid particle at y < 0."""
    if half_y is not None:
        return bool(half_y)
    fluid = snap["kind"] == FLUID
    return bool(fluid.any() and snap["x"][fluid, 1].min() >= 0.0)


def mirror_y(snap: dict) -> dict:
    """The snapshot with every particle also mirrored in y = 0 (y components of vectors flipped)."""
    out = dict(snap)
    n = len(snap["x"])
    for key, a in snap.items():
        if not (isinstance(a, np.ndarray) and a.ndim >= 1 and len(a) == n):
            continue
        b = a.copy()
        if key in VECTOR_KEYS and a.ndim == 2 and a.shape[1] == 3:
            b[:, 1] = -b[:, 1]
        out[key] = np.concatenate([a, b])
    return out


def full_snapshot(snap: dict, half_y=None) -> dict:
    return mirror_y(snap) if is_half_y(snap, half_y) else snap


def drop_mask(snap: dict) -> np.ndarray:
    return (snap["phase"] == DROP) & (snap["kind"] == FLUID)


def wendland(q: np.ndarray) -> np.ndarray:
    """Wendland C2 (3D) shape, unnormalised (the interpolation is Shepard-normalised): support q < 1."""
    q = np.minimum(q, 1.0)
    return (1 - q) ** 4 * (1 + 4 * q)


class Grid:
    """A uniform grid (origin lo, spacing h, shape n) and kernel sums of particle quantities on it."""

    def __init__(self, lo, hi, h: float):
        self.lo, self.h = np.asarray(lo, float), float(h)
        self.n = np.maximum(np.ceil((np.asarray(hi, float) - self.lo) / h).astype(int) + 1, 2)

    def deposit(self, x: np.ndarray, weights) -> list[np.ndarray]:
        """Cloud-in-cell sums of each weight array on the nodes (particles outside the grid are dropped)."""
        s = (x - self.lo) / self.h
        i0 = np.floor(s).astype(np.int64)
        inside = np.all((i0 >= 0) & (i0 < self.n - 1), axis=1)
        i0, f = i0[inside], s[inside] - i0[inside]
        weights = [np.asarray(w, float)[inside] for w in weights]
        sums = [np.zeros(np.prod(self.n)) for _ in weights]
        for corner in np.ndindex(2, 2, 2):
            c = np.array(corner)
            idx = np.ravel_multi_index((i0 + c).T, self.n)
            share = np.prod(np.where(c, f, 1 - f), axis=1)
            for total, w in zip(sums, weights):
                total += np.bincount(idx, w * share, minlength=len(total))
        return [t.reshape(self.n) for t in sums]

    def smooth(self, fields: list[np.ndarray], radius: float) -> list[np.ndarray]:
        """Each field convolved with the Wendland kernel of this support radius (zero padded FFT)."""
        r = int(np.ceil(radius / self.h))
        offsets = np.arange(-r, r + 1) * self.h
        d = np.sqrt(sum(g**2 for g in np.meshgrid(offsets, offsets, offsets, indexing="ij")))
        kernel = wendland(d / radius)
        shape = tuple(self.n + 2 * r)
        k_hat = np.fft.rfftn(kernel, shape, axes=(0, 1, 2))  # kernel centred on node r: crop from r
        crop = tuple(slice(r, r + m) for m in self.n)
        axes = (0, 1, 2)
        return [np.fft.irfftn(np.fft.rfftn(f, shape, axes=axes) * k_hat, shape, axes=axes)[crop] for f in fields]

    def image(self):
        import pyvista as pv

        return pv.ImageData(dimensions=tuple(int(m) for m in self.n), spacing=(self.h,) * 3, origin=tuple(self.lo))


def shepard(num: np.ndarray, den: np.ndarray, floor: float) -> np.ndarray:
    return np.where(den > floor, num / np.maximum(den, floor), 0.0)


def drop_surface(snap: dict, dx: float, half_y=None, spacing: float = GRID_SPACING,
                 support: float = KERNEL_SUPPORT, gamma_support: float = GAMMA_SUPPORT):
    """The c = 1/2 contour of the drop (pyvista PolyData; point arrays 'c', and 'gamma' when the snapshot has
    Gamma), or None when there is no drop. Interpolation on a grid of spacing `spacing` dx, kernel supports in dx."""
    snap = full_snapshot(snap, half_y)
    drop = drop_mask(snap)
    if not drop.any():
        return None
    x = snap["x"]
    margin = (support + 2) * dx
    grid = Grid(x[drop].min(axis=0) - margin, x[drop].max(axis=0) + margin, spacing * dx)
    vol = np.asarray(snap.get("vol", np.full(len(x), dx**3)), float)
    num, den = grid.smooth(grid.deposit(x, [vol * drop, vol]), support * dx)
    c = shepard(num, den, 1e-3 * den.max())
    image = grid.image()
    image.point_data["c"] = c.ravel(order="F")
    if "gamma" in snap:
        iface = render.interface_mask(snap)
        gamma = np.nan_to_num(np.asarray(snap["gamma"], float))
        num, den = grid.smooth(grid.deposit(x[iface], [(vol * gamma)[iface], vol[iface]]), gamma_support * dx)
        image.point_data["gamma"] = shepard(num, den, 1e-6 * max(den.max(), 1e-300)).ravel(order="F")
    surface = image.contour([ISO], scalars="c")
    return surface if surface.n_points else None


# ---- pictures -----------------------------------------------------------------------------------------
def _pv():
    import pyvista as pv

    pv.OFF_SCREEN = True
    return pv


def view_axes(direction=VIEW_DIRECTION):
    """Unit vectors right, up (on the screen) and towards the camera, for a camera on `direction` (from the
    object towards the camera; not along z)."""
    direction = np.asarray(direction, float) / np.linalg.norm(direction)
    right = np.cross([0.0, 0.0, 1.0], direction)
    right /= np.linalg.norm(right)
    return right, np.cross(direction, right), direction


def view_extent(points, direction=VIEW_DIRECTION) -> np.ndarray:
    """The width, height and depth of a point set as the camera on `direction` sees it."""
    return np.ptp(np.asarray(points, float) @ np.stack(view_axes(direction), axis=1), axis=0)


def _camera(pl, centre, extent, fill: float, direction=VIEW_DIRECTION) -> float:
    """Camera on `direction` from centre, at a distance where an object of this view_extent fills `fill` of
    the view (of its height or width, whichever is tighter); returns the pixels per unit length at the centre."""
    width, height, depth = extent
    w_px, h_px = pl.window_size
    half_height = 0.5 * max(height, width * h_px / w_px) / fill
    distance = half_height / np.tan(np.radians(VIEW_ANGLE / 2)) + 0.5 * depth
    pl.camera.focal_point = tuple(centre)
    pl.camera.position = tuple(np.asarray(centre) + distance * view_axes(direction)[2])
    pl.camera.up = (0.0, 0.0, 1.0)
    pl.camera.view_angle = VIEW_ANGLE
    pl.camera.clipping_range = (0.05 * distance, 4 * distance)
    return h_px / (2 * half_height)


def plotter(px, triad: bool = True):
    """An offscreen pyvista plotter of px pixels with a white background and the x, y, z triad (lower left)."""
    pl = _pv().Plotter(off_screen=True, window_size=px)
    pl.set_background(BACKGROUND)
    if triad:
        pl.add_axes(color="black", line_width=3, viewport=(0.0, 0.0, 0.16, 0.16))
    return pl


def _shot(pl, own: bool) -> np.ndarray:
    pl.render()  # a reused plotter otherwise shows the new actors through the previous frame's camera
    img = pl.screenshot(return_img=True)[..., :3]
    if own:
        pl.close()
    return img


def surface_image(surface, gamma_range, centre, extent, pl=None, direction=VIEW_DIRECTION) -> np.ndarray:
    """The surface, coloured by its 'gamma' array in gamma_range (else the drop colour), seen from `direction`.
    A plotter passed in is reused (its actors replaced), else one of SURFACE_PX is made and closed."""
    own, pl = pl is None, pl or plotter(SURFACE_PX)
    pl.remove_actor("surface")
    if surface is not None:
        surface = surface.compute_normals(auto_orient_normals=True)
        style = dict(name="surface", smooth_shading=True, specular=0.3, show_scalar_bar=False)
        if gamma_range is not None and "gamma" in surface.point_data:
            pl.add_mesh(surface, scalars="gamma", cmap=render.GAMMA_CMAP, clim=gamma_range, **style)
        else:
            pl.add_mesh(surface, color=render.PHASE_COLOURS[DROP], **style)
    _camera(pl, centre, extent, VIEW_FILL, direction)
    return _shot(pl, own)


def particle_image(snap: dict, dx: float, gamma_range, centre, extent, pl=None) -> np.ndarray:
    """The drop's particles and the interface band of the half y >= y_c, viewed like the surface: interface
    particles coloured by Gamma (when gamma_range), the others in the phase colours; bulk and walls hidden."""
    pv = _pv()
    own, pl = pl is None, pl or plotter(PARTICLES_PX, triad=False)
    pl.remove_actor("flat")
    pl.remove_actor("gamma")
    ppu = _camera(pl, centre, extent, PARTICLE_FILL)
    x = snap["x"]
    iface = render.interface_mask(snap)
    keep = (snap["kind"] == FLUID) & (drop_mask(snap) | iface) & (x[:, 1] >= centre[1])
    point_size = max(2.0, POINT_SCALE * dx * ppu)
    gamma_on = gamma_range is not None and "gamma" in snap
    flat = keep & ~iface if gamma_on else keep
    style = dict(render_points_as_spheres=True, point_size=point_size, show_scalar_bar=False)
    if flat.any():
        cloud = pv.PolyData(np.ascontiguousarray(x[flat], float))
        cloud.point_data["rgb"] = (255 * render.particle_colours(snap)[flat]).astype(np.uint8)
        pl.add_mesh(cloud, scalars="rgb", rgb=True, name="flat", **style)
    if gamma_on and (keep & iface).any():
        on = keep & iface
        cloud = pv.PolyData(np.ascontiguousarray(x[on], float))
        cloud.point_data["gamma"] = np.asarray(snap["gamma"], float)[on]
        pl.add_mesh(cloud, scalars="gamma", cmap=render.GAMMA_CMAP, clim=gamma_range, name="gamma", **style)
    return _shot(pl, own)


def _num(value: float) -> str:
    return f"{round(float(value), 2) + 0.0:.2f}"  # no '-0.00'


def slice_mask(snap: dict, dx: float, y_centre: float) -> np.ndarray:
    return np.abs(snap["x"][:, 1] - y_centre) < dx


def drop_centre(snap: dict) -> np.ndarray:
    drop = drop_mask(snap)
    x = snap["x"][drop] if drop.any() else snap["x"]
    return x.mean(axis=0)


class Frame3DPainter:
    """Frames of FRAME_PX pixels for a series of 3D snapshots of one run (same call as render.FramePainter).

    The view's extents (view_extent) only grow along a run (from 1.15 times the first drop's), so the camera stays put
    unless the drop outgrows it; the slice's extent is fixed by the first snapshot.
    """

    def __init__(self, first: dict, dx: float, half_y=None, arrow_spacing: int = 3):
        self.dx, self.half_y, self.cell = dx, is_half_y(first, half_y), arrow_spacing * dx
        self.extent, self.plotters = None, None  # the plotters are reused from frame to frame
        self.fig = Figure(figsize=(FRAME_PX[0] / DPI, FRAME_PX[1] / DPI), dpi=DPI)
        FigureCanvasAgg(self.fig)
        x = full_snapshot(first, self.half_y)["x"]
        self.lo, self.hi = x.min(axis=0) - dx / 2, x.max(axis=0) + dx / 2

    def close(self):
        for pl in self.plotters or ():
            pl.close()
        self.plotters = None

    def paint(self, snap: dict, text: str = "", gamma_range=None, arrows: bool = True,
              velocity_scale=None) -> np.ndarray:
        """The frame of one snapshot as an (height, width, 3) uint8 array (arrows are always drawn)."""
        full = full_snapshot(snap, self.half_y)
        if "gamma" in full and gamma_range is None:
            gamma_range = render.gamma_limits(full)
        surface = drop_surface(full, self.dx, half_y=False)
        centre = drop_centre(full)
        if surface is not None:
            b = np.asarray(surface.bounds).reshape(3, 2)
            centre = b.mean(axis=1)
            extent = view_extent(surface.points)
        else:
            extent = np.full(3, 2.0)
        self.extent = np.maximum(1.15 * extent if self.extent is None else self.extent, extent)
        if self.plotters is None:
            self.plotters = plotter(SURFACE_PX), plotter(PARTICLES_PX, triad=False)
        surf = surface_image(surface, gamma_range, centre, self.extent, self.plotters[0])
        parts = particle_image(full, self.dx, gamma_range, centre, self.extent, self.plotters[1])
        return self._compose(full, surf, parts, centre, text, gamma_range, velocity_scale)

    def _compose(self, snap, surf, parts, centre, text, gamma_range, velocity_scale) -> np.ndarray:
        fig = self.fig
        fig.clear()
        W, H = FRAME_PX
        fig.figimage(surf, 0, 0, origin="upper", zorder=-1)
        fig.figimage(parts, SURFACE_PX[0], H - TITLE_PX - PARTICLES_PX[1], origin="upper", zorder=-1)
        fig.text(0.012, 1 - 0.5 * TITLE_PX / H, text, fontsize=12, va="center")
        fig.text(12 / W, (H - TITLE_PX - 22) / H, "drop surface  c = 1/2", fontsize=10, color="0.25")
        label = f"drop particles, cut open at y = {_num(centre[1])}"
        fig.text((SURFACE_PX[0] + 10) / W, (H - TITLE_PX - 22) / H, label,
                 fontsize=10, color="0.25")
        if gamma_range is not None:
            cax = fig.add_axes(((SURFACE_PX[0] - 78) / W, 0.1, 0.012, 0.36))
            bar = fig.colorbar(cm.ScalarMappable(colors.Normalize(*gamma_range), render.GAMMA_CMAP), cax=cax)
            bar.set_label("surfactant Γ")
        self._slice(snap, centre[1], velocity_scale)
        fig.canvas.draw()
        return np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()

    def _slice(self, snap, y_centre, velocity_scale):
        """The x-z slice through the drop centre with velocity arrows coloured by |v| (bottom right)."""
        fig, dx = self.fig, self.dx
        W, H = FRAME_PX
        left, width = (SURFACE_PX[0] + 48) / W, (FRAME_PX[0] - SURFACE_PX[0] - 120) / W
        top = (H - TITLE_PX - PARTICLES_PX[1] - 34) / H
        ax = fig.add_axes((left, 0.08, width, top - 0.08))
        lo, hi = self.lo, self.hi
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[2], hi[2])
        ax.set_aspect("equal", anchor="N")
        ax.set_xlabel("x", labelpad=1)
        ax.set_ylabel("z", labelpad=1)
        ax.tick_params(labelsize=8)
        ax.set_title(f"x-z slice |y - {_num(y_centre)}| < dx", fontsize=10, color="0.25")
        keep = slice_mask(snap, dx, y_centre)
        ax.apply_aspect()  # the axes position the aspect gives, for the marker size
        size = 1.5 * render._marker_size(ax, hi[0] - lo[0], hi[2] - lo[2], dx)  # a slab 2 dx thick
        colours = render.particle_colours(snap)
        colours = 0.55 * colours + 0.45  # pale, so the arrows read
        ax.scatter(snap["x"][keep, 0], snap["x"][keep, 2], s=size, c=colours[keep], marker="o", linewidths=0)
        xa, va = render.arrow_sample(snap, keep, self.cell)
        speed = np.linalg.norm(va, axis=1)
        scale = velocity_scale or float(speed.max(initial=0.0)) or 1.0
        q = ax.quiver(xa[:, 0], xa[:, 1], va[:, 0], va[:, 1], speed, cmap=VELOCITY_CMAP,
                      norm=colors.Normalize(0, scale),
                      angles="xy", scale_units="xy", scale=scale / (1.6 * self.cell), width=0.003, headwidth=3.5)
        pos = ax.get_position()
        cax = fig.add_axes((pos.x1 + 0.008, pos.y0, 0.01, pos.height))
        fig.colorbar(q, cax=cax).set_label("|v|", fontsize=9)
        cax.tick_params(labelsize=8)
