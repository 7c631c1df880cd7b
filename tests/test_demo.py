"""demos/shear_drop.py, run as a user runs it (a subprocess, headless), shortened to a few frames."""
import json

import imageio.v3 as iio
import numpy as np
import pytest
import pyvista as pv

from display import display
from launch import ENV, ROOT, python
from pictures import not_blank
from tisph.io import results
from tisph.io.vtk import read_pvd
from tisph.output import plots, render

DEMO = ROOT / "demos" / "shear_drop.py"
FRAMES = 3


def run_demo(name, *args, timeout=300):
    """demos/NAME.py ARGS as a user runs it, headless (no DISPLAY)."""
    return python(ROOT / "demos" / f"{name}.py", *args, timeout=timeout, headless=True)


def demo(*args, timeout=300):
    return run_demo("shear_drop", *args, timeout=timeout)


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("demo") / "shear_drop"
    done = demo("--arch", "cpu", "--res", "5", "--t-end", "0.1", "--frames", str(FRAMES), "--vtk", "--gif",
                "--arrows", "--out", str(out))
    assert done.returncode == 0, done.stderr[-3000:]
    return out


def test_demo_writes_every_output(run_dir):
    for name in ("config.json", "summary.json", "diagnostics.csv", "diagnostics.png", "final.png", "movie.mp4",
                 "movie.gif", "particles.pvd"):
        assert (run_dir / name).is_file(), name
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["status"] == "ok" and summary["frames"] == FRAMES
    assert summary["render_s"] > 0 and 0 < summary["render_fraction"] < 1


def test_demo_diagnostics_plot_teaches_the_right_numbers(run_dir):
    """diagnostics.png: the kernel-averaged Gamma_max (not the per-particle one, which band-edge spikes push to
    5-12) with the level 1/beta where alpha reaches 0, and D with the 2D small-deformation theory D = Ca."""
    csv = run_dir / "diagnostics.csv"
    panels = {p["column"]: p for p in plots.diagnostic_panels(csv)}
    assert list(panels) == ["D", "gamma_max_smooth"] == plots.plot_diagnostics(csv, run_dir / "again.png")
    gamma = panels["gamma_max_smooth"]
    assert np.allclose(gamma["values"], results.read_diagnostics(csv)["gamma_max_smooth"])
    (label, level), = gamma["references"]
    assert np.allclose(level, 3.0) and "1/β" in label  # the demo's beta = 1/3 (config.json parameters)
    (label, theory), = panels["D"]["references"]
    assert np.allclose(theory, 0.3) and "D = Ca" in label  # the demo's Ca = 0.3, 2D first order
    assert not_blank(iio.imread(run_dir / "diagnostics.png"))


def test_diagnostics_plot_lines_follow_the_config(tmp_path):
    """beta = 0: no 1/beta line; a scene without a deformation theory (static drop): no D line; 3D shear drop:
    Taylor (P13) and Shapira-Haber (SH) at the run's Ca and lambda; a live Ca column moves the theory line."""
    from tisph.analysis.theory import confined_deformation, taylor_deformation

    def panels(config, csv):
        (tmp_path / "config.json").write_text(json.dumps(config))
        (tmp_path / "diagnostics.csv").write_text(csv)
        return {p["column"]: p["references"] for p in plots.diagnostic_panels(tmp_path / "diagnostics.csv")}

    rows = "step,t,D,gamma_max,gamma_max_smooth\n0,0,0,1,1\n10,1,0.2,9,1.5\n"
    clean_beta = {"scene": "shear_drop", "dim": 2, "parameters": {"Ca": 0.2, "gamma0": 1.0, "beta": 0.0}}
    refs = panels(clean_beta, rows)
    assert refs["gamma_max_smooth"] == [] and np.allclose(refs["D"][0][1], 0.2)
    assert panels({"scene": "static_drop", "dim": 2, "parameters": {"beta": 0.5}}, rows)["D"] == []
    three = {"scene": "shear_drop", "dim": 3, "parameters": {"Ca": 0.2, "viscosity_ratio": 2.0, "Lz": 4.0}}
    (taylor, d_t), (walls, d_sh) = panels(three, rows)["D"]
    assert "Taylor" in taylor and np.allclose(d_t, taylor_deformation(0.2, 2.0))
    assert "Shapira" in walls and np.allclose(d_sh, confined_deformation(0.2, 4.0, 2.0))
    live = panels(clean_beta, "step,t,D,Ca\n0,0,0,0.2\n10,1,0.1,0.1\n")["D"][0][1]
    assert np.allclose(live, [0.2, 0.1])


def test_demo_frames_are_pictures_of_particles(run_dir):
    pngs = sorted((run_dir / "frames").glob("frame_*.png"))
    assert len(pngs) == FRAMES
    for png in pngs:
        pixels = iio.imread(png)[..., :3]
        assert pixels.shape == (render.FRAME_PX[1], render.FRAME_PX[0], 3)
        assert pixels.std() > 20 and len(np.unique(pixels.reshape(-1, 3), axis=0)) > 20  # not blank


def test_demo_movie_has_one_frame_per_png(run_dir):
    movie = iio.imread(run_dir / "movie.mp4", index=...)
    assert movie.shape == (FRAMES, render.FRAME_PX[1], render.FRAME_PX[0], 3)
    assert movie.std() > 20
    assert iio.imread(run_dir / "movie.gif", index=...).shape[0] == FRAMES


def test_demo_vtk_series_loads_with_the_fields(run_dir):
    series = read_pvd(run_dir / "particles.pvd")
    times = [t for t, _ in series]
    assert len(series) == FRAMES and times[0] == 0 and np.all(np.diff(times) > 0)
    config = json.loads((run_dir / "config.json").read_text())
    assert config["command"].startswith(f"python {DEMO} --arch cpu --res 5 ")  # the script as it was run
    n = config["derived"]["n_fluid"] + config["derived"]["n_wall"]
    for _, path in series:
        mesh = pv.read(path)
        assert mesh.n_points == n
        for name in ("velocity", "phase", "kind", "pressure", "density"):
            assert name in mesh.point_data, name
    assert np.abs(mesh.point_data["velocity"]).max() > 0  # the walls have set the fluid moving


def test_demo_help_and_bad_input():
    helped = demo("--help", timeout=60)
    assert helped.returncode == 0
    for option in ("--dim", "--res", "--t-end", "--preset", "--frames", "--set", "--vtk", "--gif", "--no-render",
                   "--arch", "--gui", "--gui-frames"):
        assert option in helped.stdout
    assert "Question:" in helped.stdout and "Look at:" in helped.stdout and "diagnostics.png" in helped.stdout
    bad = demo("--set", "Ca=-1", "--out", "/nonexistent-never-written", timeout=120)
    assert bad.returncode == 2 and "Ca" in bad.stderr
    unknown = demo("--preset", "no-such-case", timeout=120)  # passed through to the runner, which refuses it
    assert unknown.returncode == 2 and "preset" in unknown.stderr


@pytest.mark.slow
def test_demo_opens_the_live_window(tmp_path):
    """--gui runs the demo's case in the live window (its drawing process included), as a teacher starts it."""
    out = tmp_path / "gui"
    with display() as name:
        done = python(DEMO, "--arch", "cpu", "--res", "5", "--gui", "--gui-frames", "3", "--no-render", "--quiet",
                      "--out", str(out), env=dict(ENV, DISPLAY=name), timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "closed" and summary["window"]["frames"] >= 1
    assert not_blank(iio.imread(out / "window.png")[..., :3])


# ---- the teaching demos (demos/*.py besides shear_drop), each for a couple of frames ------------------------
TINY = ("--arch", "cpu", "--res", "5", "--quiet")
TEACHING = {  # demo: (extra arguments, files it must write, the movie's frame count)
    "clean_vs_surfactant": (("--t-end", "0.02", "--frames", "2"), ("movie.mp4", "deformation.png",
                            "clean/diagnostics.csv", "surfactant/diagnostics.csv"), 2),
    "breakup": (("--t-end", "0.02", "--frames", "2"), ("movie.mp4", "fragments.png", "diagnostics.csv"), 2),
    "tip_streaming": (("--t-end", "0.02", "--frames", "2"), ("movie.mp4", "surfactant.png", "diagnostics.csv"), 2),
    "soluble_tip_streaming": (("--t-end", "0.02", "--frames", "2"), ("movie.mp4", "surfactant.png",
                              "bi0/diagnostics.csv", "bi10/diagnostics.csv"), 2),
    "validation": (("--frames", "2", "--max-steps", "5"), ("couette.png", "couette.mp4", "laplace.png",
                   "validation.json"), 2),
}


@pytest.mark.slow
@pytest.mark.parametrize("name", TEACHING)
def test_teaching_demo_writes_a_movie_and_plots(name, tmp_path):
    extra, files, n_frames = TEACHING[name]
    out = tmp_path / name
    done = run_demo(name, *TINY, *extra, "--out", str(out))
    assert done.returncode == 0, done.stderr[-3000:]
    for rel in files:
        assert (out / rel).is_file(), rel
        if rel.endswith(".png"):
            assert not_blank(iio.imread(out / rel)), rel
    movie = iio.imread(next(out / f for f in files if f.endswith(".mp4")), index=...)
    assert movie.shape[0] == n_frames and not_blank(movie[-1])
    assert movie.shape[1] % 16 == 0 and movie.shape[2] % 16 == 0
    if name in ("clean_vs_surfactant", "soluble_tip_streaming"):  # the two runs side by side
        assert movie.shape[2] >= 2 * render.FRAME_PX[0]
        assert not_blank(movie[-1][:, : render.FRAME_PX[0]]) and not_blank(movie[-1][:, -render.FRAME_PX[0]:])
    if name == "validation":
        result = json.loads((out / "validation.json").read_text())
        assert set(result) == {"couette", "static_drop"} and np.isfinite(result["static_drop"]["laplace_dp"])


@pytest.mark.slow
def test_teaching_demos_help_and_bad_input():
    for name in TEACHING:
        helped = run_demo(name, "--help", timeout=60)
        assert helped.returncode == 0, name
        for option in ("--out", "--arch", "--quiet", "--res", f"renders/{name}"):
            assert option in helped.stdout, (name, option)
        assert "Question:" in helped.stdout and "Look at:" in helped.stdout, name  # the demo as a lesson
    bad = run_demo("breakup", "--set", "Ca", "--out", "/nonexistent-never-written", timeout=60)
    assert bad.returncode == 2 and "KEY=VALUE" in bad.stderr
