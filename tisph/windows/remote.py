"""The solver's side of the 2D live window: the window (tisph/windows/window2d.py) runs in a process of its own
(multiprocessing, spawned), and this object, in the solver's process, speaks to it through a pipe with the
interface Session drives (attach, keys, slider_changes, reset_sliders, present, close).

A frame is painted here, on the device (Screen.paint_2d: window positions and colours, a few hundred
microseconds), and sent; the window draws it while the solver goes on stepping. One frame is in flight at a
time: when the window has not yet shown the last one, a new frame is dropped (present says so, and Session
counts only the frames shown), so a slow window never holds up the solver. A frame that is saved (a
screenshot) or recorded (a movie) is waited for until the window has drawn it; a movie so holds exactly the
frames shown.
"""
from __future__ import annotations

import multiprocessing

import numpy as np

from tisph.model.params import InputError
from tisph.windows import controls, window2d
from tisph.windows.screen import Screen

OPEN_TIMEOUT_S = 60.0  # spawning the window's process: a fresh interpreter importing Taichi
CLOSE_TIMEOUT_S = 10.0


class Remote2D:
    def __init__(self, size=window2d.SIZE, window_class=window2d.Window2D):
        """Spawn the window's process (window2d.serve with window_class) and wait until its window is open."""
        context = multiprocessing.get_context("spawn")  # never fork a process that runs Taichi's threads
        self.conn, child = context.Pipe()
        self.process = context.Process(target=window2d.serve, args=(child, size, window_class), daemon=True,
                                       name="tisph-window")
        self.process.start()
        child.close()
        self.size, self.seq, self.in_flight, self.gone = size, 0, False, False
        self.pressed, self.values = [], {}
        if not self.conn.poll(OPEN_TIMEOUT_S) or self._receive() != ("ready",):
            self.process.join(1.0)
            raise InputError(f"--gui: the window could not open (its process ended with exit code "
                             f"{self.process.exitcode}; a script that opens it must start from "
                             f"`if __name__ == '__main__':`, as the window's process imports it again)")

    # -- the pipe ---------------------------------------------------------------------------------------------
    def _receive(self):
        try:
            return self.conn.recv()
        except (EOFError, OSError):
            self._lost()
            return None

    def _send(self, *message) -> bool:
        if self.gone:
            return False
        try:
            self.conn.send(message)
            return True
        except (BrokenPipeError, OSError):
            self._lost()
            return False

    def _lost(self):
        """The window's process ended (its window closed or it failed): the session ends as on ESC."""
        self.gone, self.in_flight = True, False
        self.pressed.append("quit")

    def _take(self, answer):
        """A ("shown", keys, slider values, seq, image) answer; its image (None unless asked)."""
        if answer is None:
            return None
        _, keys, values, seq, image = answer
        self.pressed.extend(keys)
        if seq == self.seq:  # answers to frames sent before the last slider setting carry stale values
            self.values = values
        self.in_flight = False
        return image

    def _collect(self):
        """The answer in flight, if it has come (without waiting)."""
        if self.in_flight and not self.gone and self.conn.poll():
            self._take(self._receive())

    def _wait(self):
        image = None
        while self.in_flight and not self.gone:
            image = self._take(self._receive())
        return image

    # -- Session's interface ----------------------------------------------------------------------------------
    def attach(self, runner):
        self.live, sim = runner.live, runner.sim
        self.screen = Screen(sim)
        st = sim.setup
        lo, hi = np.asarray(st.box_lo, float), np.asarray(st.box_hi, float)
        if sim.has_walls:  # the walls' layers lie outside the fluid box
            pad = sim.grid.hi[-1] - hi[-1]
            lo[-1], hi[-1] = lo[-1] - pad, hi[-1] + pad
        self.mapping = window2d.box_mapping(lo, hi, self.size)
        radius = max(1.0, 0.6 * self.mapping[2] * self.size[0] * st.dx)
        params = controls.slider_params(self.live.scene, self.live.values)
        self.names = [p.name for p in params]
        sliders = [(p.name, *controls.slider_range(p, self.live.values[p.name])) for p in params]
        self._wait()
        self.seq += 1
        self.values = self._slider_values()  # this run's: the last run's slider positions are no changes to it
        self._send("layout", radius, sliders, self.values, self.screen.packed_table, self.seq)

    def _slider_values(self) -> dict:
        return {name: self.live.values[name] for name in self.names if name in self.live.values}

    def reset_sliders(self):
        self.seq += 1
        self.values = self._slider_values()
        self._send("sliders", self.values, self.seq)

    def slider_changes(self) -> dict:
        return controls.moved(self.values, self.live.values)

    def keys(self) -> list:
        """Keys pressed in the window since the last call ('quit' also when the window is gone). The one place
        that takes the window's answer as it comes (Session asks for keys first in every frame): so a frame is
        sent only after the keys pressed on the last one shown were handled."""
        self._collect()
        pressed, self.pressed = self.pressed, []
        return pressed

    def present(self, info: dict, path: str | None = None, capture: bool = False) -> tuple[bool, np.ndarray | None]:
        """Paint and send a frame; (shown, image). Dropped (False) while the window still draws the last one.
        A frame to be saved to path, or captured (its image returned, for a movie), waits until the window has
        drawn it, so the file exists and the image is that frame."""
        if self.gone or self.in_flight:
            return False, None
        top = info["gamma_top"] or 1.0
        self.screen.paint_2d(*self.mapping, top)
        if not self._send("frame", self.screen.pos.to_numpy(), self.screen.rgb.to_numpy(), info, path, capture):
            return False, None
        self.in_flight = True
        if path or capture:
            return not self.gone, self._wait()
        return True, None

    def close(self):
        self._wait()
        self._send("close")
        self.process.join(CLOSE_TIMEOUT_S)
        if self.process.is_alive():
            self.process.terminate()
        self.conn.close()
