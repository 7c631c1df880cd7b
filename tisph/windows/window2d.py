"""The 2D live window (ti.GUI), in a process of its own: the particles (interface particles by Gamma over the
fixed range of controls.gamma_top, with its colour bar), a live D(t) and Gamma_max(t) trace, the parameters,
the frame rate, steps per frame and simulated time per second, and sliders for the live parameters (validated
by LiveParameters.set, like --live edits).

It draws what the solver's process sends (tisph/windows/remote.py): screen positions and colours painted on the
solver's side, and Session.info(); it sends back the keys pressed and the sliders' values. So drawing a frame
(~10-20 ms under Xvfb) runs on another core while the solver steps, instead of between its steps: Taichi holds
the interpreter lock while a kernel runs, so a thread could not overlap the two. `serve` is the process's loop.
"""

import numpy as np
import taichi as ti

from tisph.windows import controls

SIZE = (800, 520)  # window pixels (showing costs in proportion: ~10 ms a frame at this size under Xvfb)
BOX_AREA = (0.01, 0.10, 0.74, 0.52)  # left, bottom, width, height: left of the sliders (ti.GUI: top right)
TRACE_AREA = (0.46, 0.64, 0.28, 0.26)
TEXT_RGB, FRAME_RGB, D_RGB, GAMMA_RGB = 0x000000, 0x808080, 0xD9543A, 0x2A788E


def box_mapping(lo, hi, size=SIZE) -> tuple:
    """(lo_x, lo_z, scale_x, scale_z, offset_z) of Screen.paint_2d: the box [lo, hi] (x and the last axis) at
    equal pixel scales on both axes, centred in BOX_AREA of a window of `size` pixels."""
    w_px, h_px = size
    left, bottom, width, height = BOX_AREA
    scale = min(width / (hi[0] - lo[0]), height * h_px / w_px / (hi[-1] - lo[-1]))  # window-x units per length
    z_scale = scale * w_px / h_px
    return (lo[0] - (width / scale - (hi[0] - lo[0])) / 2 - left / scale, lo[-1], scale, z_scale,
            bottom + (height - (hi[-1] - lo[-1]) * z_scale) / 2)


class Window2D:
    """ti.GUI window; one per session, laid out again for each new run."""

    def __init__(self, size=SIZE):
        self.gui = ti.GUI("tisph", size, background_color=0xFFFFFF)
        self.gui.fps_limit = None  # the solver's Pacer sets the pace (ti.GUI otherwise sleeps to 60 frames/s)
        self.sliders, self.radius, self.bar = {}, 1.0, None

    def layout(self, radius: float, sliders: list, values: dict, bar: np.ndarray):
        """A run's particle radius (pixels), sliders [(name, lo, hi)] at their values, and the colour table
        (0xRRGGBB) of its colour bar."""
        self.radius, self.bar = radius, bar
        for name, lo, hi in sliders:  # ti.GUI cannot remove a slider: the sliders of the session's first run stay
            if name not in self.sliders:
                self.sliders[name] = self.gui.slider(name, lo, hi, step=(hi - lo) / 200)
        self.set_sliders(values)

    def set_sliders(self, values: dict):
        for name, slider in self.sliders.items():
            if name in values:
                slider.value = values[name]

    def slider_values(self) -> dict:
        return {name: slider.value for name, slider in self.sliders.items()}

    def keys(self) -> list:
        """Key names pressed since the last call ('quit' for ESC or the close button)."""
        pressed = []
        for e in self.gui.get_events(ti.GUI.PRESS):
            pressed.append("quit" if e.key in (ti.GUI.ESCAPE, ti.GUI.EXIT) else e.key)
        if not self.gui.running:
            pressed.append("quit")
        return pressed

    def draw(self, pos: np.ndarray, rgb: np.ndarray, info: dict):
        """One frame: particles at window positions pos (n, 2) in colours rgb (n, 0xRRGGBB), colour bar, trace,
        text; info from Session.info()."""
        self.gui.circles(pos, radius=self.radius, color=rgb)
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
        bar = self.bar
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

    def image(self) -> np.ndarray:
        """What the window shows, (height, width, 3) uint8 top row first."""
        rgba = self.gui.get_image()  # (width, height, 4) floats, bottom row first
        return (np.clip(rgba[:, ::-1, :3], 0, 1) * 255).astype(np.uint8).transpose(1, 0, 2)

    def show(self, path: str | None = None):
        self.gui.show(path)

    def close(self):
        self.gui.close()


def serve(conn, size=SIZE, window_class=Window2D):
    """The window process: ("ready",) once the window is open, then for each message from remote.Remote2D
      ("layout", radius, sliders, values, bar, seq)  a new run;
      ("sliders", values, seq)                       set the sliders (a rejected move undone);
      ("frame", pos, rgb, info, path, capture)       draw and show it (saved to path when given), and answer
                                                     ("shown", keys, slider values, seq, image if capture);
      ("close",)                                     close the window and return.
    seq numbers the slider settings, so that the solver's side knows which answers already reflect the last.
    window_class: Window2D, or a stand-in with its methods (tests/test_window.py draws without a display)."""
    window, seq = window_class(size), 0
    conn.send(("ready",))
    while True:
        try:
            message = conn.recv()
        except EOFError:  # the solver's process is gone
            break
        kind, args = message[0], message[1:]
        if kind == "close":
            break
        if kind == "layout":
            *layout, seq = args
            window.layout(*layout)
        elif kind == "sliders":
            values, seq = args
            window.set_sliders(values)
        elif kind == "frame":
            pos, rgb, info, path, capture = args
            window.draw(pos, rgb, info)
            image = window.image() if capture else None
            window.show(path)
            conn.send(("shown", window.keys(), window.slider_values(), seq, image))
    window.close()
