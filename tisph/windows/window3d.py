"""The 3D live window (ti.ui, GGUI): the drop as Taichi's Vulkan renderer draws it, steered like the 2D window.

Window3D offers gui.Window2D's interface, so gui.Session drives either. It shows the drop's particles from an
oblique orbit camera about the drop: interface particles by Gamma over the fixed range of controls.gamma_top
(viridis, with a numbered colour bar), the drop interior orange, the box as a wire frame. "cut open" (on at
the start) hides every particle at y below the drop centre, so the camera looks into the drop (a half box,
half_y, ends there already); "bulk" adds the bulk particles in a slab at that plane (the flow's plane of
shear around the drop). What the camera cannot see is not drawn (_occlude): the drop side of the interface
band and the interior behind the cut face (22 % fewer spheres at res 5; the renderer's time grows with their
number and size). GGUI sub-windows hold the text lines, the sliders of the live parameters, the view controls
and the numbers of the live D(t) and Gamma_max(t) trace, drawn on the canvas below them.

The camera: drag with the right mouse button or hold the arrow keys to orbit, the "distance" slider zooms,
"size" sets the particles' radius, "reset view". The keys are the 2D window's (controls.KEYS_HELP); the arrows
are the only extra ones (held, not events: Session never sees them).

A GGUI window belongs to the Taichi program it was opened in, and a ti.init (each new run of the session: r,
1/2/3) ends that program: drawing into the old window afterwards crashes the process (a segmentation fault,
measured with Taichi 1.7.4). So attach() opens the window for each run (destroying the previous one, which is
safe after the re-init); the view (camera, cut, bulk, size) carries over. GGUI runs with the simulation's
Taichi runtime on the cpu (and on vulkan): it opens a Vulkan device of its own, so it needs a Vulkan driver,
with Mesa's software one (lavapipe) no GPU. check_vulkan() tells before anything is written whether GGUI starts.
"""
import contextlib
import math
import os
import subprocess
import sys
import time

import numpy as np
import taichi as ti

from tisph.model.params import InputError
from tisph.model.setup import DROP
from tisph.windows import controls
from tisph.windows.screen import HIDDEN, Screen, colour_table

SIZE = (960, 600)  # window pixels (the panels need more room than the 2D window's 800 x 520)
BACKGROUND = (1.0, 1.0, 1.0)
BOX_RGB = (0.55, 0.55, 0.55)
D_RGB, GAMMA_RGB, FRAME_RGB = (0.9, 0.35, 0.25), (0.25, 0.55, 0.85), (0.5, 0.5, 0.5)
PARTICLE_RADIUS = 0.35  # times dx; the renderer's time grows with it (lavapipe: 0.5 dx takes 1.6 times as long)
# the starting view: azimuth and elevation in degrees, distance in drop radii, the particles' radius in dx
VIEW = {"azimuth": -35.0, "elevation": 25.0, "distance": 7.0, "radius": PARTICLE_RADIUS}
DISTANCE_RANGE, RADIUS_RANGE = (2.0, 15.0), (0.15, 0.7)
ORBIT_SPEED = 90.0  # degrees per second with an arrow key held
DRAG_SPEED = 180.0  # degrees per window width (or height) dragged
NOT_CUT = -1e9  # cut_y that hides nothing
SLAB = 1.5  # times dx: the layer of the drop interior and the bulk drawn at the plane y = drop centre
LEGEND_LEVELS = 5  # numbered entries of the Gamma legend

# Sub-windows: (x, y, width, height) as fractions of the window, y downwards (GGUI's imgui convention).
TEXT_BOX = (0.0, 0.0, 0.50, 0.19)
VIEW_BOX = (0.0, 0.63, 0.30, 0.29)
CONTROL_BOX = (0.63, 0.0, 0.37, 0.30)
TRACE_LABEL_BOX = (0.63, 0.31, 0.37, 0.12)
LEGEND_BOX = (0.0, 0.21, 0.12, 0.20)
KEYS_BOX = (0.0, 0.93, 1.0, 0.07)
# Canvas areas: (left, bottom, width, height), y upwards (the canvas convention).
TRACE_AREA = (0.66, 0.14, 0.32, 0.40)
BAR_WIDTH = 0.018
# imgui's layout in pixels (its default font): a sub-window's title bar and padding, and one text line
TITLE_PX, PAD_PX, FONT_PX, LINE_PX = 19, 8, 13, 17

NO_VULKAN = ("--gui in 3D: no Vulkan device found (GGUI needs one; install Mesa's software driver: apt-get install "
             "mesa-vulkan-drivers libvulkan1)")
PROBE = ("import taichi as ti; ti.init(arch=ti.cpu, log_level=ti.ERROR, offline_cache=False); "
         "w = ti.ui.Window('tisph probe', (16, 16), show_window=False); w.destroy(); print('ggui ok')")
PROBE_TIMEOUT_S = 60.0
_probed = False  # GGUI started once in this process: no need to probe again (each run of a session asks)


def check_vulkan():
    """InputError (one line) unless GGUI starts: a hidden window opened in a subprocess (without a Vulkan
    driver ti.ui.Window raises, and a broken driver may take the process down: the subprocess keeps it away
    from this one). About 0.6 s, once per process."""
    global _probed
    if _probed:
        return
    env = dict(os.environ, TI_SKIP_VERSION_CHECK="ON")
    try:
        proc = subprocess.run([sys.executable, "-c", PROBE], env=env, capture_output=True, text=True,
                              timeout=PROBE_TIMEOUT_S)
        ok = proc.returncode == 0 and proc.stdout.split()[-2:] == ["ggui", "ok"]
    except (OSError, subprocess.TimeoutExpired):
        ok = False
    if not ok:
        raise InputError(NO_VULKAN)
    _probed = True


@ti.kernel
def _occlude(pos: ti.template(), x: ti.template(), phase: ti.template(), has_normal: ti.template(), slab_lo: ti.f32,
             slab_hi: ti.f32, cut: ti.i32, bulk: ti.i32):
    """Hide what the camera could not see anyway, so that the renderer (on the cpu: lavapipe) shades fewer
    spheres: the drop side of the interface band and the drop interior except in a slab at the cut plane (the
    bulk side of the band is the skin the camera sees), and the bulk except that slab (with bulk on)."""
    for i in range(pos.shape[0]):
        if pos[i][0] < HIDDEN / 2:
            y = ti.cast(x[i][1], ti.f32)
            in_slab = slab_lo <= y and y < slab_hi
            keep = True
            if has_normal[i] == 1:
                keep = phase[i] != DROP or (cut == 1 and in_slab)
            elif phase[i] == DROP:
                keep = cut == 1 and in_slab
            else:
                keep = bulk == 1 and in_slab
            if not keep:
                pos[i] = ti.Vector([HIDDEN, HIDDEN, HIDDEN], ti.f32)


def orbit_position(centre, azimuth: float, elevation: float, distance: float) -> np.ndarray:
    """The camera's position: azimuth 0 looks along +y (x to the right, z up: the shear plane faces the
    camera), positive azimuth turns to the right, positive elevation looks down."""
    az, el = math.radians(azimuth), math.radians(elevation)
    return np.asarray(centre, float) + distance * np.array([math.sin(az) * math.cos(el),
                                                            -math.cos(az) * math.cos(el), math.sin(el)])


def box_edges(lo, hi) -> np.ndarray:
    """(24, 3): the 12 edges of the box as vertex pairs."""
    corners = np.array([[(lo, hi)[(k >> a) & 1][a] for a in range(3)] for k in range(8)], np.float32)
    pairs = [(k, k | (1 << a)) for k in range(8) for a in range(3) if not k & (1 << a)]
    return corners[np.array(pairs).ravel()]


class Window3D:
    """GGUI window; one per session (re-opened for each run, see the module doc), re-attached to each run."""

    def __init__(self, size=SIZE):
        self.size, self.window, self.screen, self.live = size, None, None, None
        self.view = dict(VIEW)
        self.cut, self.show_bulk = True, False
        self.values, self.sliders = {}, []
        self.cursor, self.clock = None, None
        self.table = colour_table()

    # -- a run ------------------------------------------------------------------------------------------------
    def attach(self, runner):
        self.live, sim = runner.live, runner.sim
        if self.window is not None:  # its Taichi program ended with this run's ti.init: open a new one
            self.window.destroy()
        self.window = ti.ui.Window("tisph", self.size, vsync=False, show_window=True)
        self.canvas, self.scene, self.gui = self.window.get_canvas(), self.window.get_scene(), self.window.get_gui()
        self.camera = ti.ui.Camera()
        self.camera.up(0.0, 0.0, 1.0)
        self.camera.fov(40)
        self.screen = Screen(sim)
        st = sim.setup
        lo, hi = np.asarray(st.box_lo, float), np.asarray(st.box_hi, float)
        self.centre = (lo + hi) / 2  # the scenes centre the drop in the box ...
        if lo[1] >= 0.0:  # ... or, in a half box (y >= 0), on its mirror plane y = 0
            self.centre[1] = lo[1]
        self.dx = st.dx
        self.edges = ti.Vector.field(3, ti.f32, 24)
        self.edges.from_numpy(box_edges(lo, hi))
        self.sliders = []
        for p in controls.slider_params(self.live.scene, self.live.values):
            if p.name in self.live.values:
                self.sliders.append((p.name, *controls.slider_range(p, self.live.values[p.name])))
        self.reset_sliders()
        self._canvas_fields()
        self.cursor, self.clock = None, None

    def _canvas_fields(self):
        n, height_px = len(self.table), self.size[1]
        x0, w = LEGEND_BOX[0] + LEGEND_BOX[2], BAR_WIDTH  # right of the legend, from its top line to its last
        first = LEGEND_BOX[1] * height_px + TITLE_PX + PAD_PX + FONT_PX / 2
        y1, y0 = 1 - first / height_px, 1 - (first + (LEGEND_LEVELS - 1) * LINE_PX) / height_px
        ys = y0 + (y1 - y0) * np.arange(n + 1) / n
        quads = [[(x0, a), (x0 + w, a), (x0 + w, b), (x0, a), (x0 + w, b), (x0, b)] for a, b in zip(ys[:-1], ys[1:])]
        self.bar = ti.Vector.field(2, ti.f32, 6 * n)
        self.bar.from_numpy(np.array(quads, np.float32).reshape(-1, 2))
        self.bar_rgb = ti.Vector.field(3, ti.f32, 6 * n)
        self.bar_rgb.from_numpy(np.repeat(self.table, 6, axis=0))
        x0, y0, w, h = TRACE_AREA
        corners = np.array([[x0, y0], [x0 + w, y0], [x0 + w, y0 + h], [x0, y0 + h]], np.float32)
        self.frame = ti.Vector.field(2, ti.f32, 8)
        self.frame.from_numpy(np.stack([corners, np.roll(corners, -1, axis=0)], axis=1).reshape(-1, 2))
        self.curves = [ti.Vector.field(2, ti.f32, 2 * (controls.TRACE_LENGTH - 1)) for _ in range(2)]

    # -- sliders and keys -------------------------------------------------------------------------------------
    def reset_sliders(self):
        self.values = {name: self.live.values[name] for name, _, _ in self.sliders}

    def slider_changes(self) -> dict:
        return controls.moved(self.values, self.live.values)

    def keys(self) -> list:
        """Keys pressed since the last call ('quit' for ESC or the close button); GGUI names SPACE ' '."""
        pressed = []
        for e in self.window.get_events(ti.ui.PRESS):
            pressed.append("quit" if e.key == ti.ui.ESCAPE else e.key)
        if not self.window.running:
            pressed.append("quit")
        return pressed

    # -- a frame ----------------------------------------------------------------------------------------------
    def draw(self, info: dict):
        """One frame: the particles in the scene, the colour legend, the trace and the panels."""
        with _quiet_taichi():
            self._draw(info)

    def _draw(self, info: dict):
        self._orbit()
        top = info["gamma_top"] or 1.0
        self.screen.paint_3d(top, self.centre[1] if self.cut else NOT_CUT, 1)
        sim = self.screen.s
        if sim.interface is not None:
            _occlude(self.screen.pos, sim.x, sim.phase, sim.interface.has_normal, self.centre[1],
                     self.centre[1] + SLAB * sim.setup.dx, int(self.cut), int(self.show_bulk))
        self.canvas.set_background_color(BACKGROUND)
        scene = self.scene
        scene.set_camera(self.camera)
        scene.ambient_light((0.55, 0.55, 0.55))
        scene.point_light(tuple(orbit_position(self.centre, self.view["azimuth"] - 30, self.view["elevation"] + 30,
                                               4 * self.view["distance"])), (0.5, 0.5, 0.5))
        scene.particles(self.screen.pos, self.view["radius"] * self.dx, per_vertex_color=self.screen.rgb)
        scene.lines(self.edges, 1.0, color=BOX_RGB)
        self.canvas.scene(scene)
        if info["gamma_top"]:
            self.canvas.triangles(self.bar, per_vertex_color=self.bar_rgb)
        self._trace(info)
        self._panels(info)

    def _orbit(self):
        """Arrow keys and right-button drags turn the camera about the drop."""
        now = time.perf_counter()
        dt = 0.0 if self.clock is None else min(now - self.clock, 0.1)
        self.clock = now
        w = self.window
        turn = ORBIT_SPEED * dt
        view = self.view
        view["azimuth"] += turn * (w.is_pressed(ti.ui.RIGHT) - w.is_pressed(ti.ui.LEFT))
        view["elevation"] += turn * (w.is_pressed(ti.ui.UP) - w.is_pressed(ti.ui.DOWN))
        cursor = w.get_cursor_pos()
        if w.is_pressed(ti.ui.RMB) and self.cursor is not None:
            view["azimuth"] -= DRAG_SPEED * (cursor[0] - self.cursor[0])
            view["elevation"] -= DRAG_SPEED * (cursor[1] - self.cursor[1])
        self.cursor = cursor
        view["azimuth"] = (view["azimuth"] + 180.0) % 360.0 - 180.0
        view["elevation"] = float(np.clip(view["elevation"], -85.0, 85.0))
        self.camera.position(*orbit_position(self.centre, view["azimuth"], view["elevation"], view["distance"]))
        self.camera.lookat(*self.centre)
        self.camera.up(0.0, 0.0, 1.0)

    def _trace(self, info: dict):
        self.canvas.lines(self.frame, 0.002, color=FRAME_RGB)
        data = info["trace"]
        if len(data) < 2:
            return
        x0, y0, w, h = TRACE_AREA
        t = (data[:, 0] - data[0, 0]) / max(data[-1, 0] - data[0, 0], 1e-12)
        for field, column, scale, colour in ((self.curves[0], 1, _d_top(data), D_RGB),
                                             (self.curves[1], 2, info["gamma_top"], GAMMA_RGB)):
            if not scale or not np.isfinite(data[:, column]).all():
                continue
            pts = np.stack([x0 + w * t, y0 + h * np.clip(data[:, column] / scale, 0, 1)], axis=1).astype(np.float32)
            segments = np.full((field.shape[0] // 2, 2, 2), -10.0, np.float32)  # unused: off the canvas
            segments[:len(pts) - 1, 0], segments[:len(pts) - 1, 1] = pts[:-1], pts[1:]
            field.from_numpy(segments.reshape(-1, 2))
            self.canvas.lines(field, 0.004, color=colour)

    def _panels(self, info: dict):
        g = self.gui
        with g.sub_window("tisph", *TEXT_BOX):
            g.text(f"{info['title']}   t = {info['t']:.3f}   {info['state']}")
            g.text(info["parameters"])
            g.text(f"{info['fps']:.0f} frames/s  {info['steps_per_frame']} steps/frame  "
                   f"{info['rate']:.3f} time units/s")
            if info["message"]:
                g.text(info["message"])
        with g.sub_window("live parameters", *CONTROL_BOX):
            for name, lo, hi in self.sliders:
                shown = self.values[name]
                new = g.slider_float(name, shown, lo, hi)
                if new != float(np.float32(shown)):  # moved (GGUI hands back the f32 of what it was given)
                    self.values[name] = new
        with g.sub_window("view", *VIEW_BOX):
            self.cut = g.checkbox("cut open at y = centre", self.cut)
            self.show_bulk = g.checkbox("bulk at y = centre", self.show_bulk)
            self.view["distance"] = g.slider_float("distance", self.view["distance"], *DISTANCE_RANGE)
            self.view["radius"] = g.slider_float("size", self.view["radius"], *RADIUS_RANGE)
            if g.button("reset view"):
                self.view = dict(VIEW)
            g.text("orbit: right mouse drag, arrows")
        data = info["trace"]
        with g.sub_window("shape", *TRACE_LABEL_BOX):
            d_now = f"{data[-1, 1]:.4f}" if len(data) else "-"
            g.text(f"D = {d_now}   (red, axis 0 - {_d_top(data):.2g})", color=D_RGB)
            if info["gamma_top"]:
                gamma_now = f"{data[-1, 2]:.3f}" if len(data) and np.isfinite(data[-1, 2]) else "-"
                g.text(f"Gamma_max = {gamma_now}   (blue, axis 0 - {info['gamma_top']:.3g})", color=GAMMA_RGB)
        if info["gamma_top"]:
            top = info["gamma_top"]
            beta = self.live.values.get("beta", 0.0)
            note = " = 1/beta" if beta > 0 and abs(top * beta - 1) < 1e-9 else ""
            with g.sub_window("Gamma", *LEGEND_BOX):  # the colour bar is drawn beside these lines
                for k in range(LEGEND_LEVELS - 1, -1, -1):
                    g.text(f"{top * k / (LEGEND_LEVELS - 1):.3g}{note if k == LEGEND_LEVELS - 1 else ''}")
        with g.sub_window("keys", *KEYS_BOX):
            g.text(controls.KEYS_HELP)

    # -- output -----------------------------------------------------------------------------------------------
    def present(self, info: dict, path: str | None = None, capture: bool = False) -> tuple[bool, np.ndarray | None]:
        """Draw and show a frame (saved to path when given); (True: always shown, its image when captured)."""
        self.draw(info)
        image = self.image() if capture else None
        self.show(path)
        return True, image

    def show(self, path: str | None = None):
        if path:
            self.window.save_image(str(path))  # this frame, before show() presents it
        self.window.show()

    def image(self) -> np.ndarray:
        """What the window shows, (height, width, 3) uint8 top row first."""
        rgba = self.window.get_image_buffer_as_numpy()  # (width, height, 4) floats, bottom row first
        return (np.clip(rgba[:, ::-1, :3], 0, 1) * 255).astype(np.uint8).transpose(1, 0, 2)

    def close(self):
        if self.window is not None:
            self.window.destroy()
            self.window = None


@contextlib.contextmanager
def _quiet_taichi():
    """Taichi's warnings off while GGUI compiles its own staging kernels (under the solver's f64 default each
    warns 'Assign may lose precision: f32 <- f64' on the terminal, harmless)."""
    level = next((lv for lv in (ti.TRACE, ti.DEBUG, ti.INFO, ti.WARN) if ti._logging.is_logging_effective(lv)), None)
    if level is not None:
        ti.set_logging_level(ti.ERROR)
    try:
        yield
    finally:
        if level is not None:
            ti.set_logging_level(level)


def _d_top(data: np.ndarray) -> float:
    """The trace's D axis: 0 to 0.5, or to the largest D shown."""
    return max(0.5, float(np.nanmax(data[:, 1])) if len(data) else 0.5)
