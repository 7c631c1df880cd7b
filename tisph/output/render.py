"""Pictures from snapshots (numpy arrays), never from the solver: headless matplotlib (Agg).

A frame shows the x-z plane (in 3D a slab around the median y): bulk and drop phases in flat colours, walls
grey, interface particles coloured by the surfactant concentration Gamma with a colour bar when the snapshot
carries 'gamma', with a soluble surfactant the carrier phase's particles coloured by the bulk concentration C
(a second colour bar), a line of text with t and the scene parameters, and optionally velocity arrows. Frames
have a fixed pixel size (FRAME_PX), so a series of them makes a movie.
"""
from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import numpy as np  # noqa: E402
from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from tisph.model.setup import FLUID, WALL  # noqa: E402

PHASE_COLOURS = np.array([[0.62, 0.75, 0.88], [0.85, 0.33, 0.2]])
WALL_COLOUR = np.array([0.35, 0.35, 0.35])
GAMMA_CMAP = "viridis"
BULK_CMAP = "Blues"  # white (C = 0) to dark blue: under the viridis interface, apart from the drop's orange
FRAME_PX = (960, 544)  # width, height: multiples of 16, as video encoders want
DPI = 100
AXES_RECT = (0.06, 0.1, 0.8, 0.78)  # left, bottom, width, height (figure fractions)
COLOURBAR_RECT = (0.89, 0.18, 0.018, 0.62)
BULK_AXES_RECT = (0.06, 0.1, 0.74, 0.78)  # with a bulk colour bar too: narrower axes, two bars
BULK_COLOURBAR_RECTS = ((0.815, 0.18, 0.016, 0.62), (0.925, 0.18, 0.016, 0.62))  # Gamma, C
MARKER_SCALE = 1.3  # discs slightly wider than dx: a disordered particle cloud still looks filled
PNG_COMPRESSION = 3  # zlib level: fast, and frames of flat colours stay small
# scene parameters shown on a frame when the scene has them, with their printed names
FRAME_PARAMS = {"Ca": "Ca", "Re": "Re", "viscosity_ratio": "λ", "gamma0": "Γ0", "Pe_s": "Pe_s", "beta": "β"}
SURFACTANT_PARAMS = ("gamma0", "Pe_s", "beta")  # not shown for a clean interface (gamma0 = 0)


def particle_colours(snap: dict) -> np.ndarray:
    colours = PHASE_COLOURS[np.clip(snap["phase"], 0, len(PHASE_COLOURS) - 1)]
    colours[snap["kind"] == WALL] = WALL_COLOUR
    return colours


def interface_mask(snap: dict) -> np.ndarray:
    """Fluid particles on the interface: the solver's 'has_normal' flag (in every snapshot of a run with surface
    tension); none without it."""
    fluid = snap["kind"] == FLUID
    if "has_normal" not in snap:
        return np.zeros(len(fluid), bool)
    return np.asarray(snap["has_normal"]).astype(bool) & fluid


def view_mask(snap: dict, dx: float) -> np.ndarray:
    """All particles in 2D; in 3D the slab |y - median y| < dx (the x-z plane through the drop centre)."""
    x = snap["x"]
    if x.shape[1] == 2:
        return np.ones(len(x), bool)
    return np.abs(x[:, 1] - np.median(x[:, 1])) < dx


def _marker_size(ax, x_range, z_range, dx) -> float:
    """Scatter size (points^2) of a disc MARKER_SCALE particle spacings wide."""
    fig_w, fig_h = ax.figure.get_size_inches()
    _, _, w, h = ax.get_position().bounds
    points_per_unit = 72 * min(w * fig_w / x_range, h * fig_h / z_range)
    return max(0.25, (MARKER_SCALE * dx * points_per_unit) ** 2)


GAMMA_PERCENTILE = 98.0  # the top of the Gamma colour range: particles above it show in the top colour


def gamma_limits(snap: dict) -> tuple[float, float]:
    """Colour range for Gamma: 0 to the GAMMA_PERCENTILE-th percentile of the finite interface values (at
    least a tiny positive number). Not the maximum: particles at the edge of the band, with a tiny area A,
    carry single spikes of m_s / A (docs/limits.md) that would squeeze the whole surface into one colour."""
    gamma = np.asarray(snap["gamma"], float)[interface_mask(snap)]
    gamma = gamma[np.isfinite(gamma)]
    return 0.0, float(max(np.percentile(gamma, GAMMA_PERCENTILE) if gamma.size else 0.0, 1e-12))


def bulk_limits(snap: dict) -> tuple[float, float]:
    """Colour range for the bulk C over the carrier particles: its (100 - GAMMA_PERCENTILE)-th to
    GAMMA_PERCENTILE-th percentile, so the depletion or enrichment next to the interface shows although C
    varies by a few per cent; 0 to the top when C is uniform to 1e-3."""
    c = np.asarray(snap["bulk_concentration"], float)[np.asarray(snap["bulk_carrier"], bool)]
    if not c.size:
        return 0.0, 1e-12
    lo, hi = (float(np.percentile(c, q)) for q in (100.0 - GAMMA_PERCENTILE, GAMMA_PERCENTILE))
    return (lo, hi) if hi - lo > 1e-3 * abs(hi) else (0.0, max(hi, 1e-12))


def arrow_sample(snap: dict, keep, cell: float):
    """Positions and x-z velocities of about one fluid particle per cell x cell square."""
    fluid = np.flatnonzero(keep & (snap["kind"] == FLUID))
    x, v = snap["x"][fluid][:, [0, -1]], snap["v"][fluid][:, [0, -1]]
    _, first = np.unique(np.floor(x / cell).astype(np.int64), axis=0, return_index=True)
    return x[first], v[first]


def frame_text(snap: dict, title: str = "", params: dict | None = None, deformation=None) -> str:
    parts = [title] if title else []
    parts.append(f"t = {snap['t']:.3f}")
    params = params or {}
    clean = params.get("gamma0", 1.0) == 0
    for key, name in FRAME_PARAMS.items():
        if key in params and not (clean and key in SURFACTANT_PARAMS):
            parts.append(f"{name} = {params[key]:.3g}")
    if deformation is not None:
        parts.append(f"D = {deformation:.3f}")
    return "    ".join(parts)


class FramePainter:
    """Frames of FRAME_PX pixels for a series of snapshots of one run.

    The axes, ticks and colour bar are drawn once into a background; each frame restores it and draws only
    the particles, the text and the arrows (blitting), which is several times faster than a full redraw.
    The x-z extent is fixed by the first snapshot (the particles stay in the box).
    """

    def __init__(self, first: dict, dx: float, arrow_spacing: int = 4):
        self.dx, self.cell = dx, arrow_spacing * dx
        self.fig = Figure(figsize=(FRAME_PX[0] / DPI, FRAME_PX[1] / DPI), dpi=DPI)
        FigureCanvasAgg(self.fig)
        soluble = "bulk_concentration" in first
        self.ax = ax = self.fig.add_axes(BULK_AXES_RECT if soluble else AXES_RECT)
        bars = BULK_COLOURBAR_RECTS if soluble else (COLOURBAR_RECT,)
        x = first["x"]
        lo, hi = x.min(axis=0) - dx / 2, x.max(axis=0) + dx / 2
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[-1], hi[-1])
        ax.set_aspect("equal")
        ax.set_xlabel("x")
        ax.set_ylabel("z")
        size = _marker_size(ax, hi[0] - lo[0], hi[-1] - lo[-1], dx)
        empty = np.zeros((0, 2))
        self.flat = ax.scatter(empty[:, 0], empty[:, 1], s=size, marker="o", linewidths=0, animated=True)
        self.gamma, self.bulk = None, None
        if "gamma" in first:
            self.gamma = ax.scatter(empty[:, 0], empty[:, 1], c=np.zeros(0), cmap=GAMMA_CMAP, s=size, marker="o",
                                    linewidths=0, animated=True)
            self.fig.colorbar(self.gamma, cax=self.fig.add_axes(bars[0])).set_label("surfactant Γ")
        if soluble:
            self.bulk = ax.scatter(empty[:, 0], empty[:, 1], c=np.zeros(0), cmap=BULK_CMAP, s=size, marker="o",
                                   linewidths=0, animated=True)
            self.fig.colorbar(self.bulk, cax=self.fig.add_axes(bars[1])).set_label("bulk surfactant C")
        self.text = self.fig.text(0.06, 0.95, "", fontsize=11, va="top", animated=True)
        self.background, self.clim, self.bulk_clim = None, None, None

    def paint(self, snap: dict, text: str = "", gamma_range=None, arrows: bool = False,
              velocity_scale=None) -> np.ndarray:
        """The frame of one snapshot as an (height, width, 3) uint8 array."""
        x = snap["x"]
        keep = view_mask(snap, self.dx)
        on_interface = interface_mask(snap) & keep if self.gamma is not None else np.zeros(len(x), bool)
        flat = keep & ~on_interface
        artists = [self.flat]
        if self.bulk is not None:
            carried = flat & np.asarray(snap["bulk_carrier"], bool)
            flat &= ~carried
            self.bulk.set_offsets(x[carried][:, [0, -1]])
            self.bulk.set_array(np.asarray(snap["bulk_concentration"], float)[carried])
            clim = bulk_limits(snap)
            if clim != self.bulk_clim:
                self.bulk.set_clim(*clim)
                self.bulk_clim, self.background = clim, None
            artists.append(self.bulk)
        self.flat.set_offsets(x[flat][:, [0, -1]])
        self.flat.set_facecolor(particle_colours(snap)[flat])
        if self.gamma is not None:
            gamma = np.asarray(snap["gamma"], float)[on_interface]
            self.gamma.set_offsets(x[on_interface][:, [0, -1]])
            self.gamma.set_array(gamma)
            clim = tuple(gamma_range or gamma_limits(snap))
            if clim != self.clim:  # the colour bar changes: redraw the background
                self.gamma.set_clim(*clim)
                self.clim, self.background = clim, None
            artists.append(self.gamma)
        if arrows:
            xa, va = arrow_sample(snap, keep, self.cell)
            speed = velocity_scale or float(np.max(np.linalg.norm(va, axis=1), initial=0.0)) or 1.0
            artists.append(self.ax.quiver(xa[:, 0], xa[:, 1], va[:, 0], va[:, 1], angles="xy", scale_units="xy",
                                          scale=speed / (0.9 * self.cell), width=0.0015, color="k", alpha=0.6,
                                          animated=True))
        self.text.set_text(text)
        canvas = self.fig.canvas
        if self.background is None:
            canvas.draw()  # everything but the animated artists
            self.background = canvas.copy_from_bbox(self.fig.bbox)
        canvas.restore_region(self.background)
        for artist in artists:
            self.ax.draw_artist(artist)
        self.fig.draw_artist(self.text)
        if arrows:
            artists[-1].remove()
        return np.asarray(canvas.buffer_rgba())[..., :3].copy()


def write_png(path, pixels: np.ndarray):
    import imageio.v2 as imageio

    imageio.imwrite(path, pixels, compress_level=PNG_COMPRESSION)
