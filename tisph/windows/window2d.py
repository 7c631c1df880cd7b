"""The 2D live window (ti.GUI): the particles (interface particles by Gamma over the fixed range of
controls.gamma_top, with its colour bar), a live D(t) and Gamma_max(t) trace, the parameters, the frame rate,
steps per frame and simulated time per second, and sliders for the live parameters (validated by
LiveParameters.set, like --live edits). session.Session drives it between steps.
"""

import numpy as np
import taichi as ti

from tisph.windows import controls
from tisph.windows.screen import Screen

SIZE = (800, 520)  # window pixels (showing costs in proportion: ~10 ms a frame at this size under Xvfb)
BOX_AREA = (0.01, 0.10, 0.74, 0.52)  # left, bottom, width, height: left of the sliders (ti.GUI: top right)
TRACE_AREA = (0.46, 0.64, 0.28, 0.26)
TEXT_RGB, FRAME_RGB, D_RGB, GAMMA_RGB = 0x000000, 0x808080, 0xD9543A, 0x2A788E


class Window2D:
    """ti.GUI window; one per session, re-attached to each new run."""

    def __init__(self, size=SIZE):
        self.gui = ti.GUI("tisph", size, background_color=0xFFFFFF)
        self.gui.fps_limit = None  # the Pacer sets the pace (ti.GUI otherwise sleeps to 60 frames/s)
        self.sliders, self.names = {}, []

    def attach(self, runner):
        self.live, sim = runner.live, runner.sim
        self.screen = Screen(sim)
        st = sim.setup
        lo, hi = np.asarray(st.box_lo, float), np.asarray(st.box_hi, float)
        if sim.has_walls:  # the walls' layers lie outside the fluid box
            pad = sim.grid.hi[-1] - hi[-1]
            lo[-1], hi[-1] = lo[-1] - pad, hi[-1] + pad
        w_px, h_px = self.gui.res
        left, bottom, width, height = BOX_AREA
        scale = min(width / (hi[0] - lo[0]), height * h_px / w_px / (hi[-1] - lo[-1]))  # window-x units per length
        z_scale = scale * w_px / h_px  # equal pixel scales on both axes; the box centred in its area
        self.mapping = (lo[0] - (width / scale - (hi[0] - lo[0])) / 2 - left / scale, lo[-1], scale, z_scale,
                        bottom + (height - (hi[-1] - lo[-1]) * z_scale) / 2)
        self.radius = max(1.0, 0.6 * scale * w_px * st.dx)
        # ti.GUI cannot remove a slider: the sliders of the session's first run stay
        for p in controls.slider_params(self.live.scene, self.live.values):
            if p.name not in self.sliders:
                lo_s, hi_s = controls.slider_range(p, self.live.values[p.name])
                self.sliders[p.name] = self.gui.slider(p.name, lo_s, hi_s, step=(hi_s - lo_s) / 200)
        self.reset_sliders()

    def reset_sliders(self):
        for name, slider in self.sliders.items():
            if name in self.live.values:
                slider.value = self.live.values[name]

    def slider_changes(self) -> dict:
        return {k: s.value for k, s in self.sliders.items()
                if k in self.live.values and abs(s.value - self.live.values[k]) > 1e-12}

    def keys(self) -> list:
        """Key names pressed since the last call ('quit' for ESC or the close button)."""
        pressed = []
        for e in self.gui.get_events(ti.GUI.PRESS):
            pressed.append("quit" if e.key in (ti.GUI.ESCAPE, ti.GUI.EXIT) else e.key)
        if not self.gui.running:
            pressed.append("quit")
        return pressed

    def draw(self, info: dict):
        """One frame: particles, colour bar, trace, text; info from Session.info()."""
        lo_x, lo_z, sx, sz, oz = self.mapping
        top = info["gamma_top"] or 1.0
        self.screen.paint_2d(lo_x, lo_z, sx, sz, oz, top)
        self.gui.circles(self.screen.pos.to_numpy(), radius=self.radius, color=self.screen.rgb.to_numpy())
        if info["gamma_top"]:
            self._colour_bar(info["gamma_top"])
        self._trace(info)
        lines = [f"{info['title']}  t = {info['t']:.3f}  {info['state']}   {info['fps']:.0f} frames/s  "
                 f"{info['steps_per_frame']} steps/frame  {info['rate']:.3f} time units/s", info["parameters"]]
        for k, line in enumerate(lines):  # ti.GUI text has no line breaks, and costs ~1.5 ms a call
            self.gui.text(line, (0.01, 0.99 - 0.045 * k), font_size=15, color=TEXT_RGB)
        self.gui.text(info["message"] or controls.KEYS_HELP, (0.01, 0.035), font_size=14, color=TEXT_RGB)

    def _colour_bar(self, top: float):
        """The colour table as 2 x 256 triangles in one call, with its ends labelled."""
        bar = self.screen.packed_table
        n, (x0, y0, w, h) = len(bar), (0.25, 0.05, 0.45, 0.022)
        xs = x0 + w * np.arange(n + 1) / n
        left, right = np.stack([xs[:-1], np.full(n, y0)], 1), np.stack([xs[1:], np.full(n, y0)], 1)
        up = np.array([0.0, h])
        self.gui.triangles(np.concatenate([left, right]), np.concatenate([right, right + up]),
                           np.concatenate([left + up, left + up]), color=np.concatenate([bar, bar]))
        self.gui.text(f"Gamma: 0 ... {top:.3g}", (x0 + w + 0.01, y0 + h), font_size=14, color=TEXT_RGB)

    def _trace(self, info: dict):
        x0, y0, w, h = TRACE_AREA
        corners = np.array([[x0, y0], [x0 + w, y0], [x0 + w, y0 + h], [x0, y0 + h]])
        self.gui.lines(corners, np.roll(corners, -1, axis=0), radius=1, color=FRAME_RGB)
        data = info["trace"]
        d_top = max(0.5, float(np.nanmax(data[:, 1])) if len(data) else 0.5)
        label = f"D (red, 0-{d_top:.2g})"
        if info["gamma_top"]:
            label += f"  Gamma max (blue, 0-{info['gamma_top']:.3g})"
        self.gui.text(label, (x0, y0 + h + 0.035), font_size=14, color=TEXT_RGB)
        if len(data) < 2:
            return
        t = (data[:, 0] - data[0, 0]) / max(data[-1, 0] - data[0, 0], 1e-12)
        for column, scale, colour in ((1, d_top, D_RGB), (2, info["gamma_top"], GAMMA_RGB)):
            if not scale or not np.isfinite(data[:, column]).all():
                continue
            pts = np.stack([x0 + w * t, y0 + h * np.clip(data[:, column] / scale, 0, 1)], axis=1)
            self.gui.lines(pts[:-1], pts[1:], radius=1.5, color=colour)

    def show(self, path: str | None = None):
        self.gui.show(path)

    def image(self) -> np.ndarray:
        """What the window shows, (height, width, 3) uint8 top row first."""
        rgba = self.gui.get_image()  # (width, height, 4) floats, bottom row first
        return (np.clip(rgba[:, ::-1, :3], 0, 1) * 255).astype(np.uint8).transpose(1, 0, 2)

    def close(self):
        self.gui.close()
