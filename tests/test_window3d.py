"""The 3D live window (tisph/windows/window3d.py, GGUI) under a private Xvfb with Mesa's software Vulkan (lavapipe).

A `run --gui` in 3D draws a few frames and saves the last as window.png: it must show the drop (not blank),
with the interface in its Gamma colour (uniform Gamma0 = 1 at the start, a third of the colour range [0, 1/beta]
for beta = 1/3, so viridis(1/3)) and the cut-open interior in the drop's orange. Shaded spheres keep the hue of
their colour and change its brightness (measured: the skin's median pixel is 0.9 viridis(1/3)), so a pixel
matches a colour when its RGB vector points the same way (cosine > 0.995) at 0.4 to 1.3 times its length.
Measured at res 4 (window 960 x 600): 44-70 % of the central crop in the Gamma colour, 6-10 % orange.

A restart (the r key, scripted) re-initialises Taichi, which a GGUI window does not survive: the window is opened
again for the new run, which must draw and save as the first did.

Without a Vulkan device the run is refused before anything is written (exit 2, one line). VK_ICD_FILENAMES (and
the newer VK_DRIVER_FILES) naming a missing file hide every driver from the Vulkan loader, lavapipe included:
ti.ui.Window then raises 'Vulkan must be available for GGUI' (measured).

Without a Vulkan device or Xvfb the window tests are skipped, except on CI (CI set), where that is a failure.
"""
import json

import numpy as np
import pytest

from display import display
from launch import ENV, python, require
from tisph.model.params import InputError
from tisph.windows.screen import PHASE_RGB, colour_table
from tisph.windows.window3d import NO_VULKAN, SIZE, check_vulkan

ARGS = ["--preset", "fig2-surfactant", "--dim", "3", "--res", "4", "--quiet"]
NO_DEVICE = "no Vulkan device for GGUI: apt-get install mesa-vulkan-drivers libvulkan1"


@pytest.fixture(scope="module")
def vulkan():
    try:
        check_vulkan()
    except InputError:
        require(False, NO_DEVICE)


def matches(pixels: np.ndarray, rgb) -> np.ndarray:
    """Pixels (k, 3) in [0, 1] of the colour rgb, shaded: the same direction, 0.4 to 1.3 times as bright."""
    ref = np.asarray(rgb, float)
    length = np.linalg.norm(pixels, axis=1)
    cosine = pixels @ ref / (length * np.linalg.norm(ref) + 1e-12)
    ratio = length / np.linalg.norm(ref)
    return (cosine > 0.995) & (ratio > 0.4) & (ratio < 1.3)


def check_picture(path):
    """window.png shows the drop: many colours, the Gamma colour of the interface and the orange interior,
    in the middle of the window (between the panels: the colour bar there has every Gamma colour)."""
    import imageio.v3 as iio

    rgb = iio.imread(path)[..., :3]
    assert rgb.shape == (SIZE[1], SIZE[0], 3), rgb.shape
    h, w = rgb.shape[:2]
    crop = rgb[int(0.20 * h):int(0.92 * h), int(0.31 * w):int(0.62 * w)].reshape(-1, 3).astype(float) / 255
    distinct = len(np.unique(rgb.reshape(-1, 3), axis=0))
    background = (crop.min(axis=1) > 0.98).mean()
    gamma = matches(crop, colour_table()[round(255 / 3)]).mean()
    orange = matches(crop, PHASE_RGB[1]).mean()
    print(f"\n{path.name}: {distinct} colours; middle: {background:.0%} background, {gamma:.0%} Gamma colour "
          f"viridis(1/3), {orange:.0%} drop orange")
    assert distinct > 50
    assert background < 0.9
    assert gamma > 0.10
    assert orange > 0.01


@pytest.mark.slow
def test_3d_window_draws_the_gamma_colours(vulkan, tmp_path):
    out = tmp_path / "out"
    with display() as screen:
        proc = python("-m", "tisph", "run", *ARGS, "--gui", "--gui-frames", "5", "--out", out,
                      env=dict(ENV, DISPLAY=screen), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert json.loads((out / "summary.json").read_text())["status"] == "closed"
    check_picture(out / "window.png")
    assert "TaichiWarning" not in proc.stderr  # GGUI's own kernels compile quietly


RESTART = """
import sys
import numpy as np
from tisph import cli
from tisph.windows import window3d

W = window3d.Window3D
keys, attach, show, calls, runs = W.keys, W.attach, W.show, [0], [0]

def scripted(self):
    calls[0] += 1
    return keys(self) + (["r"] if calls[0] == 2 else [])

def counted(self, runner):
    attach(self, runner)
    runs[0] += 1
    print("attached", runs[0], flush=True)

def saved(self, path=None):
    if path:  # the frame window.png gets, as the movie recorder takes it
        np.save(sys.argv[1] + "/image.npy", self.image())
    show(self, path)

W.keys, W.attach, W.show = scripted, counted, saved
sys.exit(cli.main(["run", *sys.argv[2:], "--gui", "--gui-frames", "4", "--out", sys.argv[1]]))
"""


@pytest.mark.slow
def test_3d_window_after_a_restart(vulkan, tmp_path):
    """r at the second frame: a second run in the same folder (a fresh Taichi runtime), which the window draws;
    image() (what the movie recorder takes) is the frame saved as window.png, top row first."""
    import imageio.v3 as iio

    out = tmp_path / "out"
    with display() as screen:
        proc = python("-c", RESTART, out, *ARGS, env=dict(ENV, DISPLAY=screen), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert [line for line in proc.stdout.splitlines() if line.startswith("attached")] == ["attached 1", "attached 2"]
    assert json.loads((out / "summary.json").read_text())["status"] == "closed"
    check_picture(out / "window.png")
    assert np.array_equal(np.load(out / "image.npy"), iio.imread(out / "window.png")[..., :3])


def test_3d_window_without_vulkan_is_one_line(tmp_path):
    """Needs neither a device nor a display server (the probe fails before a window would open)."""
    env = {k: v for k, v in ENV.items() if k not in ("VK_ADD_DRIVER_FILES", "VK_ADD_ICD_FILENAMES")}
    missing = str(tmp_path / "no_such_icd.json")
    env.update(VK_ICD_FILENAMES=missing, VK_DRIVER_FILES=missing, DISPLAY=env.get("DISPLAY") or ":0")
    out = tmp_path / "out"
    proc = python("-m", "tisph", "run", *ARGS, "--gui", "--out", out, env=env, cwd=tmp_path, timeout=120)
    assert proc.returncode == 2, proc.stderr[-3000:]
    lines = proc.stderr.strip().splitlines()
    assert lines == [f"error: {NO_VULKAN}"], lines
    assert "--gui" in lines[0]
    assert not out.exists()
