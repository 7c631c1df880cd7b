"""Interactive 2D window (ti.GUI): the running drop, sliders for the live parameters, pause, reset, screenshot.

Keys: SPACE pause/resume, r reset to t = 0, s screenshot (PNG in the output directory), ESC quit.
Slider moves go through LiveParameters.set, so they are validated exactly like --live edits.
"""
import os

import numpy as np
import taichi as ti

from .model import DROP, WALL
from .params import InputError

PHASE_RGB = (0x9EBFE0, 0xD9543A)
WALL_RGB, RIM_RGB = 0x595959, 0x1A1A1A


def check_display(dim: int):
    """--gui needs a display and (here) a 2D scene; a one-line InputError otherwise."""
    if dim != 2:
        raise InputError("--gui: the interactive window draws 2D runs (3D needs Vulkan GGUI); use --frames for "
                         "3D pictures")
    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise InputError("--gui: no display found (DISPLAY is not set); run headless with --frames N for a movie")


class LiveWindow:
    def __init__(self, live, box_lo, box_hi, dx, out_dir, size=960):
        self.live, self.out_dir, self.dx = live, out_dir, dx
        self.lo, self.span = np.asarray(box_lo, float), float(np.max(np.asarray(box_hi) - box_lo))
        extent = (np.asarray(box_hi) - box_lo) / self.span
        self.gui = ti.GUI("tisph", (size, max(64, int(size * extent[-1] * 1.4))), background_color=0xFFFFFF)
        self.sliders = {}
        for p in live.scene.params.params:
            if p.live:
                hi = p.hi if p.hi is not None else 10 * live.values[p.name]
                hi = min(hi, max(5.0 * live.values[p.name], p.lo or 0.0) or hi)
                self.sliders[p.name] = self.gui.slider(p.name, p.lo or 0.0, hi, step=(hi - (p.lo or 0.0)) / 200)
                self.sliders[p.name].value = live.values[p.name]
        self.paused, self.reset_requested, self.shots = False, False, 0

    def events(self) -> bool:
        """Handle keys; False once the window should close."""
        for e in self.gui.get_events(ti.GUI.PRESS):
            if e.key in (ti.GUI.ESCAPE, ti.GUI.EXIT):
                return False
            if e.key == ti.GUI.SPACE:
                self.paused = not self.paused
            elif e.key == "r":
                self.reset_requested = True
            elif e.key == "s":
                self.shots += 1
                self.gui.show(str(self.out_dir / f"screenshot_{self.shots:03d}.png"))
        return self.gui.running

    def apply_sliders(self) -> str:
        changes = {k: s.value for k, s in self.sliders.items() if abs(s.value - self.live.values[k]) > 1e-12}
        if not changes:
            return ""
        try:
            self.live.set(**changes)
            return ""
        except InputError as err:
            for k, s in self.sliders.items():
                s.value = self.live.values[k]
            return str(err)

    def draw(self, snap: dict, message: str = ""):
        x = snap["x"]
        pos = (x - self.lo) / self.span
        width, height = self.gui.res
        pos[:, 1] = pos[:, 1] * width / height + 0.1  # equal scales on both axes, room above for the sliders
        colour = np.array(PHASE_RGB)[np.clip(snap["phase"], 0, 1)]
        colour[snap["kind"] == WALL] = WALL_RGB
        if "has_normal" in snap:
            colour[(snap["has_normal"] == 1) & (snap["phase"] == DROP)] = RIM_RGB
        self.gui.circles(pos, radius=max(1.0, 0.5 * self.gui.res[0] * self.dx / self.span),
                         color=colour.astype(np.uint32))
        state = "paused (SPACE)" if self.paused else "running"
        self.gui.text(f"t = {snap['t']:.3f}  {state}  r reset, s screenshot  {message}", (0.01, 0.99),
                      font_size=16, color=0x000000)
        self.gui.show()
