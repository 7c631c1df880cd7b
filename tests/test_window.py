"""The live window (tisph/windows: session, window2d, controls, screen): a scripted window drives the Session
through every key (restart, preset switch, recording, screenshot, quit, a rejected and an accepted slider
change), each run an ordinary run directory; the real 2D window under Xvfb draws Gamma colours and its colour
bar; the device-side shape agrees with diagnostics.deformation; the frame pacing; bad --gui options are one
line and exit 2."""
import json
import time

import imageio
import imageio.v3 as iio
import numpy as np
import pytest

from display import display
from launch import ENV, tisph
from tisph.app.run import RunRequest, execute, run
from tisph.windows import controls, session
from tisph.windows.screen import colour_table

SMALL = ["--preset", "fig2-surfactant", "--res", "5", "--t-end", "0.3"]


class ScriptedWindow:
    """Session's window interface (remote.Remote2D's) without a display: keys and slider moves come from a
    script of (frame, event)."""

    def __init__(self, script):
        self.script, self.frame, self.drawn, self.shown = dict(script), 0, [], []

    def attach(self, runner):
        from tisph.windows.screen import Screen

        self.live, self.screen, self.moves = runner.live, Screen(runner.sim), {}

    def keys(self):
        self.frame += 1
        event = self.script.pop(self.frame, None)
        if isinstance(event, dict):
            self.moves = event
            return []
        return [event] if event else []

    def slider_changes(self):
        moves, self.moves = self.moves, {}
        return moves

    def reset_sliders(self):
        self.reset = dict(self.live.values)

    def present(self, info, path=None, capture=False):
        self.drawn.append(info)
        image = np.full((64, 96, 3), 40 * (len(self.drawn) % 6), np.uint8)
        if path:
            iio.imwrite(path, image)
        self.shown.append(path)
        return True, image if capture else None

    def close(self):
        self.closed = True


class SlowWindow:
    """window2d.Window2D's methods without a display, for window2d.serve in the window's process (spawned: it
    imports this module): each frame takes DRAW_S, several of the solver's frames at a step or two each; at the
    2nd frame shown the Ca slider moved to 99 (refused), at the 3rd and the 7th the m key, at the 5th the s key,
    at the 8th ESC."""

    DRAW_S = 0.15

    def __init__(self, size):
        self.frames, self.values = 0, {}

    def layout(self, radius, sliders, values, bar):
        self.values = dict(values)

    def set_sliders(self, values):
        self.values.update(values)

    def slider_values(self):
        return dict(self.values)

    def keys(self):
        return {3: ["m"], 5: ["s"], 7: ["m"], 8: ["quit"]}.get(self.frames, [])

    def draw(self, pos, rgb, info):
        time.sleep(self.DRAW_S)
        self.frames += 1
        if self.frames == 2:
            self.values["Ca"] = 99.0

    def image(self):
        """The frame's number, and 1 while the Ca slider stands at the refused 99."""
        return np.full((32, 48, 3), (self.frames, self.values["Ca"] == 99.0, 0), np.uint8)

    def show(self, path=None):
        if path:
            iio.imwrite(path, self.image())

    def close(self):
        pass


def session_run(tmp_path, monkeypatch, script, **request):
    window = ScriptedWindow(script)
    monkeypatch.setattr(session, "open_window", lambda dim: window)
    monkeypatch.setenv("DISPLAY", ":scripted")  # check_display looks for one; the scripted window needs none
    req = RunRequest(**{"preset": "fig2-surfactant", "res": 5, "t_end": 0.3, "out": str(tmp_path / "live"),
                        "quiet": True, "gui": True, **request})
    return session.interactive(req, execute), window


def test_session_sliders_recording_and_screenshot(tmp_path, monkeypatch):
    script = {2: {"Ca": 0.3}, 3: {"Ca": 99.0}, 4: "m", 8: "m", 9: "s", 11: "quit"}
    (code, summary), window = session_run(tmp_path, monkeypatch, script)
    assert code == 0 and window.closed and summary["status"] == "closed"
    out = tmp_path / "live"
    # the accepted slider move reached the run and is logged; the rejected one reset the sliders, with its reason
    log = json.loads((out / "summary.json").read_text())["live_changes"]
    assert [(e["name"], e["new"]) for e in log] == [("Ca", 0.3)]
    assert window.reset["Ca"] == 0.3 and any("'Ca' = 99" in d["message"] for d in window.drawn)
    # m ... m recorded the frames in between into a movie; s saved the next frame
    assert imageio.v2.get_reader(out / "recording_001.mp4").count_frames() == 4
    assert (out / "screenshot_001.png").exists() and window.shown[8] == str(out / "screenshot_001.png")  # frame 9
    # every frame carried the trace, the frame rate and the fixed Gamma range (1/beta = 3)
    info = window.drawn[-1]
    assert info["gamma_top"] == pytest.approx(3.0) and info["trace"].shape == (10, 3) and info["steps_per_frame"] >= 1
    window_stats = summary["window"]
    assert window_stats["frames"] == 10 and window_stats["frames_per_s"] > 0 and window_stats["steps_per_frame"] >= 1


def test_window_process_drops_frames_it_cannot_draw_and_waits_for_a_screenshot(tmp_path, monkeypatch):
    """The 2D window draws in its own process (remote.Remote2D, window2d.serve): a window slower than the
    solver's frames gets the newest frame when it is free, the others are dropped, not waited for; a screenshot
    is the frame after its key, a movie the frames shown while recording; the keys and the refused slider move
    of the frames shown reach the session."""
    from tisph.windows.remote import Remote2D

    monkeypatch.setattr(session, "open_window", lambda dim: Remote2D(window_class=SlowWindow))
    monkeypatch.setenv("DISPLAY", ":stand-in")
    req = RunRequest(preset="fig2-surfactant", res=5, t_end=100.0, out=str(tmp_path / "w"), quiet=True, gui=True)
    code, summary = session.interactive(req, execute)
    assert code == 0 and summary["status"] == "closed"  # ESC at the 8th frame shown
    stats = summary["window"]
    assert stats["frames"] == 8 and stats["frames_dropped"] > 0
    shot = iio.imread(tmp_path / "w" / "screenshot_001.png")[0, 0]
    assert shot[0] == 6  # the frame after the s key
    assert shot[1] == 0 and "live_changes" not in summary  # Ca = 99 refused (outside its range), the slider set back
    movie = imageio.v2.get_reader(tmp_path / "w" / "recording_001.mp4")
    assert movie.count_frames() == 4  # m after the 3rd frame shown ... m after the 7th: the 4th to the 7th


def test_beta_slider_carries_alpha_hat_and_keeps_the_tension(tmp_path, monkeypatch):
    (code, summary), window = session_run(tmp_path, monkeypatch, {2: {"beta": 0.5}, 4: "quit"})
    assert code == 0
    changes = {e["name"]: e["new"] for e in summary["live_changes"]}
    assert changes == {"beta": 0.5, "alpha_hat_ratio": pytest.approx(2.0)}  # 1/(1 - beta Gamma0), Gamma0 = 1
    assert not any(d["message"] for d in window.drawn)  # accepted, no rejection shown
    assert controls.gamma_top({"gamma0": 1.0, "beta": 0.5}) == window.drawn[-1]["gamma_top"] == pytest.approx(2.0)
    names = [p.name for p in controls.slider_params(window.live.scene, window.live.values)]
    assert "alpha_hat_ratio" not in names and "Bi" not in names  # an insoluble run: no exchange to change
    soluble_values = {**window.live.values, "soluble_in": "bulk"}
    soluble = [p.name for p in controls.slider_params(window.live.scene, soluble_values)]
    assert {"Bi", "Pe_b"} <= set(soluble)


@pytest.mark.slow
def test_session_restart_and_preset_switch(tmp_path, monkeypatch):
    script = {2: {"Ca": 0.3}, 4: "r", 7: "1", 9: "quit"}
    (code, summary), window = session_run(tmp_path, monkeypatch, script)
    assert code == 0 and summary["status"] == "closed"
    # r started the run again in its folder from t = 0, with the parameters as they were (Ca = 0.3)
    first = tmp_path / "live"
    assert json.loads((first / "config.json").read_text())["parameters"]["Ca"] == 0.3
    rows = (first / "diagnostics.csv").read_text().splitlines()
    assert rows[1].split(",")[1] == "0.0"
    # 1 started the clean preset in its own folder, with the preset's own values
    clean = json.loads((tmp_path / "live-fig2-clean" / "config.json").read_text())
    assert clean["preset"] == "fig2-clean" and clean["parameters"]["gamma0"] == 0.0
    assert window.drawn[-1]["gamma_top"] is None and window.drawn[-1]["title"] == "fig2-clean"


@pytest.mark.slow
def test_session_after_t_end_waits_for_a_key_and_frame_limit(tmp_path, monkeypatch):
    (code, summary), window = session_run(tmp_path, monkeypatch, {60: "quit"}, t_end=0.02)
    assert code == 0 and summary["status"] == "ok" and summary["t"] >= 0.02 - 1e-12
    assert window.drawn[-1]["state"] == "finished" and "finished at t" in window.drawn[-1]["message"]
    (code, summary), window = session_run(tmp_path, monkeypatch, {}, gui_frames=3)
    assert code == 0 and summary["status"] == "closed" and len(window.drawn) == 3
    assert window.shown[-1] == str(tmp_path / "live" / "window.png") and (tmp_path / "live" / "window.png").exists()


def test_live_shape_matches_the_diagnostics(ti_cpu):
    from tisph import Simulation

    sim = Simulation(preset="fig7-tipstreaming", res=5)
    sim.advance(1.0)
    from tisph.windows.screen import Screen

    screen = Screen(sim.solver)
    screen.shape()  # the first call finds the centroid from (0, 0)
    assert screen.shape() == pytest.approx(sim.diagnostics()["D"], rel=1e-9)


def test_pacer_holds_the_frame_budget():
    pacer = controls.Pacer(target_fps=30, smoothing=1.0)
    pacer.stepped(0.010, 2)  # 5 ms a step
    pacer.drawn(0.013)  # 20 ms of the 33 ms budget left
    assert pacer.steps_per_frame == 4
    pacer.drawn(0.050)  # drawing alone over budget: still one step a frame
    assert pacer.steps_per_frame == 1


def test_gamma_range_is_fixed_by_the_isotherm():
    assert controls.gamma_top({"gamma0": 1.0, "beta": 1 / 3}) == pytest.approx(3.0)
    assert controls.gamma_top({"gamma0": 1.0, "beta": 0.05}) == pytest.approx(controls.GAMMA_TOP_MAX)
    assert controls.gamma_top({"gamma0": 0.0, "beta": 1 / 3}) is None


def test_bad_gui_options_are_one_line(tmp_path, monkeypatch, capsys):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    for request, message in ((dict(gui=True), "--gui: no display found"),
                             (dict(gui_frames=3), "--gui-frames 3: allowed a whole number >= 1, with --gui")):
        out = tmp_path / "x"
        assert run(RunRequest(preset="fig2-clean", res=5, out=str(out), **request), session.interactive)[0] == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and message in err[0], err
        assert not out.exists()


@pytest.mark.slow
def test_window_2d_draws_gamma_colours(tmp_path):
    with display() as name:
        out = tmp_path / "w"
        env = dict(ENV, DISPLAY=name)
        proc = tisph("run", *SMALL, "--gui", "--gui-frames", "8", "--out", out, "--quiet", env=env)
    assert proc.returncode == 0, proc.stderr
    assert json.loads((out / "summary.json").read_text())["status"] == "closed"
    image = iio.imread(out / "window.png")[..., :3].astype(float) / 255
    pixels = image.reshape(-1, 3)
    # the uniform Gamma0 = 1 of the interface is 1/3 of the range [0, 1/beta = 3]: viridis(1/3)
    target = colour_table()[85]
    assert (np.abs(pixels - target).max(axis=1) < 0.03).sum() > 100
    # the colour bar: the table's two ends
    for end in (colour_table()[0], colour_table()[255]):
        assert (np.abs(pixels - end).max(axis=1) < 0.03).sum() > 10
    assert len(np.unique((pixels * 255).astype(int), axis=0)) > 50  # not blank
