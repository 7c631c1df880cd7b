"""What the 2D and the 3D live windows share, without drawing anything: the keys, the preset switch, slider
ranges, the fixed Gamma colour range, the live trace, the frame pacing and the movie recorder.

Keys: SPACE pause/resume, r reset to t = 0, s screenshot, m start/stop recording a movie, 1/2/3 switch to the
clean / Pe_s = 10 / tip-streaming preset (a fresh run in its own folder), ESC quit.
"""
from __future__ import annotations

import time
from collections import deque
from pathlib import Path

import numpy as np

PRESET_KEYS = {"1": "fig2-clean", "2": "fig2-surfactant", "3": "fig7-tipstreaming"}
KEYS_HELP = "SPACE pause  r reset  s screenshot  m record  1 clean  2 Pe_s=10  3 tip streaming  ESC quit"
TARGET_FPS = 30.0  # what a class watches smoothly (issue: >= 30 frames/s)
GAMMA_TOP_MAX = 4.0  # times Gamma0: the colour range stops here when 1/beta is further away
TRACE_LENGTH = 400  # samples in the live D(t) trace (one per frame)


def gamma_top(values: dict) -> float | None:
    """Top of the fixed Gamma colour range: the level where the linear isotherm's tension vanishes, 1/beta
    (P14; the paper's tips approach it), or GAMMA_TOP_MAX Gamma0 when that is nearer; None without surfactant.
    Fixed for the run (it changes only with a live beta), so colours mean the same in every frame."""
    gamma0 = values.get("gamma0", 0.0)
    if not gamma0:
        return None
    beta = values.get("beta", 0.0)
    return min(1.0 / beta if beta > 0 else np.inf, GAMMA_TOP_MAX * gamma0)


NO_SLIDER = ("alpha_hat_ratio", "D_n_ratio")  # follows beta (linked); a numerical smoothing knob
SOLUBLE_SLIDERS = ("Pe_b", "Bi")  # only for a run with a soluble surfactant


def slider_params(scene, values: dict) -> list:
    """The live parameters a window offers as sliders (all but NO_SLIDER; SOLUBLE_SLIDERS only when the run's
    surfactant is soluble)."""
    soluble = values.get("soluble_in", "none") != "none"
    return [p for p in scene.params.params
            if p.live and p.name not in NO_SLIDER and (soluble or p.name not in SOLUBLE_SLIDERS)]


def linked(changes: dict, values: dict) -> dict:
    """The full change a slider move makes. With the linear isotherm, beta carries alpha_hat_ratio =
    1/(1 - beta Gamma0) with it (P14), so the drop keeps its tension alpha(Gamma0) = alpha0 and its Ca: the
    paper's "same initial reference conditions" (docs/paper.md, Breakup regimes); beta Gamma0 >= 1 is left for
    LiveParameters.set to refuse. A beta moved alone would be refused as inconsistent."""
    from tisph.scenes.surfactant_params import linear_alpha_hat_ratio

    out = dict(changes)
    g0 = values.get("gamma0", 0.0)
    if "beta" in out and g0 and values.get("isotherm", "linear") == "linear":
        ratio = linear_alpha_hat_ratio(out["beta"], g0)
        if ratio < np.inf:
            out["alpha_hat_ratio"] = ratio
    return out


def moved(positions: dict, values: dict) -> dict:
    """The sliders whose positions differ from the run's values: {name: position}."""
    return {k: v for k, v in positions.items() if k in values and abs(v - values[k]) > 1e-12}


def slider_range(param, value: float) -> tuple[float, float]:
    """(lo, hi) of a live parameter's slider: its declared range, cut to 5x the starting value."""
    lo = param.lo or 0.0
    hi = param.hi if param.hi is not None else 10 * value
    return lo, min(hi, max(5.0 * value, lo) or hi)


class Trace:
    """The last TRACE_LENGTH (t, D, Gamma_max) samples."""

    def __init__(self):
        self.samples = deque(maxlen=TRACE_LENGTH)

    def add(self, t: float, d: float, gamma_max: float | None):
        self.samples.append((t, d, np.nan if gamma_max is None else gamma_max))

    def clear(self):
        self.samples.clear()

    def arrays(self) -> np.ndarray:
        return np.array(self.samples, float).reshape(-1, 3)


class Pacer:
    """Steps per frame that hold TARGET_FPS: the frame budget minus the drawing time, over the time of a step
    (both smoothed over the last frames); at least one step, and the measured frame rate for the screen."""

    def __init__(self, target_fps: float = TARGET_FPS, smoothing: float = 0.2):
        self.budget, self.smoothing = 1.0 / target_fps, smoothing
        self.step_s, self.draw_s, self.frame_s = None, None, None
        self.steps_per_frame, self.last = 1, None

    def _mix(self, old, new):
        return new if old is None else (1 - self.smoothing) * old + self.smoothing * new

    def stepped(self, seconds: float, steps: int):
        if steps:
            self.step_s = self._mix(self.step_s, seconds / steps)

    def drawn(self, seconds: float):
        self.draw_s = self._mix(self.draw_s, seconds)
        now = time.perf_counter()
        if self.last is not None:
            self.frame_s = self._mix(self.frame_s, now - self.last)
        self.last = now
        if self.step_s:
            self.steps_per_frame = max(1, int((self.budget - self.draw_s) / self.step_s))

    def pause(self):
        """After a pause the frame clock restarts (the wait is not a slow frame)."""
        self.last = None

    @property
    def fps(self) -> float:
        return 1.0 / self.frame_s if self.frame_s else 0.0


class Recorder:
    """m starts a movie (recording_NNN.mp4 in the output folder) of exactly what the window shows, m again
    closes it."""

    def __init__(self, out_dir):
        self.out_dir, self.writer, self.path, self.count, self.frames = Path(out_dir), None, None, 0, 0

    @property
    def on(self) -> bool:
        return self.writer is not None

    def toggle(self) -> str:
        """Start or stop; returns a line for the screen."""
        if self.writer is None:
            from tisph.output.movie import open_mp4

            self.count += 1
            self.path = self.out_dir / f"recording_{self.count:03d}.mp4"
            # played back at the pace it was watched
            self.writer, self.frames = open_mp4(self.path, fps=int(TARGET_FPS)), 0
            return f"recording {self.path.name}"
        return f"saved {self.close()}"

    def add(self, rgb: np.ndarray):
        """A (height, width, 3) uint8 frame, cropped to multiples of 16 as the encoder wants."""
        if self.writer is not None:
            h, w = (rgb.shape[0] // 16) * 16, (rgb.shape[1] // 16) * 16
            self.writer.append_data(np.ascontiguousarray(rgb[:h, :w]))
            self.frames += 1

    def close(self) -> str | None:
        if self.writer is None:
            return None
        self.writer.close()
        self.writer = None
        return f"{self.path} ({self.frames} frames)"
