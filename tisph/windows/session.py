"""The live windows' session: a run you watch and steer. `run --gui` opens the 2D window (window2d.py,
ti.GUI, drawn in a process of its own through remote.py, while the solver steps) or the 3D
one (tisph/windows/window3d.py, ti.ui GGUI, in this process); Session drives either between the solver's steps, and
interactive runs the window's runs. Keys: controls.KEYS_HELP. Each run the window shows is an ordinary run
directory (diagnostics.csv, summary.json, ...): r starts the run again with the parameters as they are now
(same folder), 1/2/3 start a preset in the folder OUT-PRESET; a run the window closes ends with status
'closed'.
"""
from __future__ import annotations

import os
import time
from dataclasses import replace
from pathlib import Path

import taichi as ti

from tisph.model.params import InputError
from tisph.windows import controls

SHOWN = {"Ca": "Ca", "Re": "Re", "viscosity_ratio": "lambda", "gamma0": "Gamma0", "Pe_s": "Pe_s", "beta": "beta"}


def check_display(dim: int):
    """--gui needs a display; a one-line InputError otherwise (3D also needs a Vulkan device: window3d)."""
    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise InputError("--gui: no display found (DISPLAY is not set); run headless with --frames N for a movie")
    if dim == 3:
        from tisph.windows.window3d import check_vulkan

        check_vulkan()


class Session:
    """Drives a window over runs: called by Runner after every step (False: stop the run), draws every
    Pacer.steps_per_frame steps, keeps the window alive after a run ends, and says what comes next."""

    def __init__(self, window, out: Path, frame_limit: int | None = None):
        self.window, self.out, self.frame_limit = window, out, frame_limit
        self.pacer, self.trace, self.frames, self.shots = controls.Pacer(), controls.Trace(), 0, 0
        self.recorder = controls.Recorder(out)
        self.paused, self.message, self.action, self.pending, self.shot = False, "", None, 0, None
        self.clock = time.perf_counter()

    def attach(self, runner):
        self.runner, self.pending, self.paused = runner, 0, False
        self.counts = {"frames": 0, "dropped": 0, "steps": 0, "draw_s": 0.0, "first": None, "last": None}
        self.trace.clear()
        self.recorder.out_dir = runner.prep.out
        self.window.attach(runner)
        self.t0_wall, self.t0_sim = time.perf_counter(), runner.sim.t

    def __call__(self, runner) -> bool:
        self.pending += 1
        if self.pending < self.pacer.steps_per_frame:
            return True
        self.pacer.stepped(time.perf_counter() - self.clock, self.pending)
        self.counts["steps"] += self.pending
        self.pending = 0
        return self.frame("running")

    def frame(self, state: str) -> bool:
        """Draw, handle keys and sliders, hold while paused; False once an action ends the run."""
        while True:
            start = time.perf_counter()
            self.handle_keys()
            if self.action:
                return False
            changes = self.window.slider_changes()
            if changes:
                try:
                    self.runner.live.set(**controls.linked(changes, self.runner.live.values))
                except InputError as err:
                    self.window.reset_sliders()
                    self.message = str(err)
            self.sample()
            last = self.frame_limit and self.frames + 1 >= self.frame_limit
            if last:
                self.shot = self.runner.prep.out / "window.png"
            info = self.info("paused (SPACE)" if self.paused and state == "running" else state)
            shown, image = self.window.present(info, str(self.shot) if self.shot else None, self.recorder.on)
            if shown:
                self.frames += 1
                if image is not None:
                    self.recorder.add(image)
                if self.shot:
                    self.message, self.shot = f"saved {self.shot}", None
                if last:
                    self.action = "quit"
                    return False
                self.pacer.drawn(time.perf_counter() - start)
            self.clock = time.perf_counter()
            if state == "running" and not self.paused:
                self.count_frame(self.clock - start, shown)
            if not self.paused:
                return True
            self.pacer.pause()
            time.sleep(1 / controls.TARGET_FPS)

    def count_frame(self, draw_s: float, shown: bool):
        c = self.counts
        if not shown:  # the window was still drawing the last frame (remote.Remote2D)
            c["dropped"] += int(c["first"] is not None)
            return
        c["frames"] += 1
        c["draw_s"] += draw_s
        if c["first"] is None:  # from the first frame on: compiling the step kernels is not counted
            c["first"], c["steps"] = (self.clock, self.runner.sim.t), 0
        c["last"] = (self.clock, self.runner.sim.t)

    def stats(self) -> dict:
        """For summary.json: frames shown while running, frames/s and simulated time per wall second between
        the first and the last of them, steps per frame, the solver's time per frame outside its steps (ms: keys,
        sliders, the trace, painting and handing the frame over, or drawing it in 3D), and the frames dropped
        because the window was still drawing the last one."""
        c = self.counts
        if c["first"] is None or c["frames"] < 2:
            return {"frames": c["frames"]}
        wall = c["last"][0] - c["first"][0]
        return {"frames": c["frames"], "frames_per_s": (c["frames"] - 1) / wall,
                "time_units_per_s": (c["last"][1] - c["first"][1]) / wall,
                "steps_per_frame": c["steps"] / (c["frames"] - 1), "draw_ms": 1e3 * c["draw_s"] / c["frames"],
                "frames_dropped": c["dropped"]}

    def linger(self, state: str):
        """After a run ended (t_end or a failure): the window stays, paused, until an action."""
        self.paused = True
        while not self.action:
            self.frame(state)

    def handle_keys(self):
        for key in self.window.keys():
            if key == "quit":
                self.action = "quit"
            elif key == ti.GUI.SPACE or key == " ":
                self.paused = not self.paused
            elif key == "r":
                self.action = "reset"
            elif key in controls.PRESET_KEYS:
                self.action = "preset:" + controls.PRESET_KEYS[key]
            elif key == "s":  # saved by the next show()
                self.shots += 1
                self.shot = self.runner.prep.out / f"screenshot_{self.shots:03d}.png"
            elif key == "m":
                self.message = self.recorder.toggle()

    def sample(self):
        sim = self.runner.sim
        gamma = float(sim.surfactant.smoothed_max()) if sim.surfactant is not None else None
        self.trace.add(sim.t, self.window.screen.shape(), gamma)

    def info(self, state: str) -> dict:
        sim, values = self.runner.sim, self.runner.live.values
        wall = time.perf_counter() - self.t0_wall
        shown = [f"{label} {values[k]:.4g}" for k, label in SHOWN.items()
                 if k in values and (values.get("gamma0") or k not in ("Pe_s", "beta"))]
        return {"t": sim.t, "state": state, "fps": self.pacer.fps, "steps_per_frame": self.pacer.steps_per_frame,
                "rate": (sim.t - self.t0_sim) / wall if wall > 0 else 0.0, "message": self.message,
                "title": self.runner.prep.request.preset or self.runner.prep.scene.name, "parameters": "  ".join(shown),
                "trace": self.trace.arrays(), "gamma_top": controls.gamma_top(values)}

    def close(self):
        saved = self.recorder.close()
        if saved:
            print(f"window: movie {saved}")
        self.window.close()


def open_window(dim: int):
    if dim == 3:
        from tisph.windows.window3d import Window3D

        return Window3D()
    from tisph.windows.remote import Remote2D

    return Remote2D()


def interactive(req, execute) -> tuple[int, dict | None]:
    """The window's runs: the request, then as the keys say a restart (r) or a preset (1/2/3), until the
    window closes. `execute(prep, observer)` is run.execute; returns the last run's (exit code, summary)."""
    from tisph.app.run import prepare

    check_display(req.dim)
    original, session, base, result = replace(req), None, None, (0, None)
    while True:
        prep = prepare(req)
        base = base or prep.out
        if session is None:
            session = Session(open_window(prep.request.dim), prep.out, req.gui_frames)
        session.action = None
        result = execute(prep, session)
        if not session.action:
            code, summary = result
            session.message = (f"finished at t = {summary['t']:.4g}: r run again, 1/2/3 preset, ESC quit" if code == 0
                               else f"{summary.get('failure', 'stopped')}: r run again")
            session.linger("finished" if code == 0 else "failed")
        action = session.action
        if action == "quit":
            session.close()
            return result
        if action == "reset":  # again from t = 0, with the parameters as they are now
            req = replace(req, overrides={**req.overrides, **session.runner.live.current()})
        else:
            name = action.split(":", 1)[1]
            req = replace(original, preset=name, scene=None, overrides={}, t_end=None,
                          out=f"{base}-{name}")
        session.message = ""
