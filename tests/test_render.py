"""Rendering from synthetic snapshots (no solver): frames, Gamma colouring, 3D slices, movies, VTK files."""
import imageio.v3 as iio
import numpy as np
import pytest
import pyvista as pv

from tisph.io.vtk import read_pvd, write_pvd, write_vtp
from tisph.output import plots, render
from tisph.output.movie import FrameWriter, picture, write_gif

DX = 0.1


def snapshot(dim=2, t=0.5, gamma=False):
    """A lattice shear box: bulk, a drop of radius 1 (phase 1), wall layers, a linear shear velocity."""
    axes = [np.arange(-2 + DX / 2, 2, DX)] + ([np.arange(-1 + DX / 2, 1, DX)] if dim == 3 else []) + \
           [np.arange(-1.6 + DX / 2, 1.6, DX)]
    x = np.stack([g.ravel() for g in np.meshgrid(*axes, indexing="ij")], axis=1)
    kind = (np.abs(x[:, -1]) > 1.3).astype(np.int32)
    r = np.linalg.norm(x, axis=1)
    phase = ((r < 1) & (kind == 0)).astype(np.int32)
    v = np.zeros_like(x)
    v[:, 0] = x[:, -1]
    snap = {"x": x, "v": v, "phase": phase, "kind": kind, "rho": 1 + 0.01 * x[:, 0], "p": x[:, -1] ** 2,
            "vol": np.full(len(x), DX**dim), "acc": np.zeros_like(x), "t": t, "step": 7}
    if gamma:
        rim = (np.abs(r - 1) < 1.5 * DX) & (kind == 0)
        snap["has_normal"] = rim.astype(np.int32)
        snap["gamma"] = np.where(rim, 1 + 0.8 * x[:, 0], 0.0)
    return snap


def region(pixels, rect):
    """The pixels inside a figure-fraction rectangle (left, bottom, width, height)."""
    h, w, _ = pixels.shape
    left, bottom, width, height = rect
    return pixels[int(h * (1 - bottom - height)):int(h * (1 - bottom)), int(w * left):int(w * (left + width))]


def colour_fraction(pixels, colour, tol=12):
    return np.mean(np.all(np.abs(pixels.astype(int) - np.round(255 * np.asarray(colour))) <= tol, axis=-1))


def test_frame_has_the_fixed_size_and_shows_both_phases_and_walls(tmp_path):
    pixels = picture(snapshot(), DX, tmp_path / "f.png", "t = 0.5")
    assert pixels.shape == (render.FRAME_PX[1], render.FRAME_PX[0], 3)
    assert iio.imread(tmp_path / "f.png").shape[:2] == pixels.shape[:2]
    assert pixels.std() > 20  # not blank
    assert colour_fraction(pixels, render.PHASE_COLOURS[0]) > 0.1
    assert colour_fraction(pixels, render.PHASE_COLOURS[1]) > 0.03
    assert colour_fraction(pixels, render.WALL_COLOUR) > 0.02


def test_gamma_colours_the_interface_and_adds_a_colour_bar():
    plain = render.FramePainter(snapshot(), DX).paint(snapshot())
    snap = snapshot(gamma=True)
    coloured = render.FramePainter(snap, DX).paint(snap, gamma_range=(0.0, 2.0))
    bar_plain, bar = (region(p, render.COLOURBAR_RECT) for p in (plain, coloured))
    assert len(np.unique(bar_plain.reshape(-1, 3), axis=0)) <= 2  # white: no colour bar
    assert len(np.unique(bar.reshape(-1, 3), axis=0)) > 50  # a colour map
    # the drop's rim is no longer drawn in the drop colour
    assert colour_fraction(coloured, render.PHASE_COLOURS[1]) < colour_fraction(plain, render.PHASE_COLOURS[1])


def test_bulk_concentration_colours_the_carrier_phase_with_its_own_bar():
    """A soluble surfactant's snapshot: the bulk phase is drawn by C (BULK_CMAP over its robust range, a second
    colour bar), the drop, which does not carry it, keeps its flat colour."""
    from matplotlib import colormaps

    snap = snapshot(gamma=True)
    bulk = (snap["kind"] == 0) & (snap["phase"] == 0)
    snap["bulk_carrier"] = bulk
    snap["bulk_concentration"] = np.where(bulk, 1.0 + 0.2 * np.tanh(snap["x"][:, 0]), 0.0)
    lo, hi = render.bulk_limits(snap)
    assert 0.8 < lo < 0.85 and 1.15 < hi < 1.2  # the 2nd to 98th percentile of C over the carriers
    pixels = render.FramePainter(snap, DX).paint(snap, gamma_range=(0.0, 2.0))
    gamma_bar, bulk_bar = (region(pixels, rect) for rect in render.BULK_COLOURBAR_RECTS)
    for bar in (gamma_bar, bulk_bar):
        assert len(np.unique(bar.reshape(-1, 3), axis=0)) > 50
    assert colour_fraction(pixels, render.PHASE_COLOURS[0]) < 0.01  # no flat bulk colour left
    assert colour_fraction(pixels, render.PHASE_COLOURS[1]) > 0.01
    lut = colormaps[render.BULK_CMAP](np.linspace(0.3, 1.0, 32))[:, :3]  # the map's blues (not its white end)
    assert sum(colour_fraction(pixels, c, tol=6) for c in lut) > 0.1


def test_gamma_range_ignores_band_edge_spikes():
    """A few band-edge particles with Gamma = 40 among a surface at 1..2 do not set the colour range."""
    n = 500
    gamma = np.r_[np.linspace(1.0, 2.0, n - 3), 40.0, 35.0, 30.0]
    snap = {"gamma": gamma, "has_normal": np.ones(n, int), "kind": np.zeros(n, int)}
    lo, hi = render.gamma_limits(snap)
    assert lo == 0.0 and 1.9 < hi <= 2.0


def test_interface_mask_is_the_solver_flag_on_fluid_particles():
    snap = snapshot(gamma=True)
    rim = snap["has_normal"].astype(bool) & (snap["kind"] == 0)
    assert rim.any() and np.array_equal(render.interface_mask(snap), rim)
    del snap["has_normal"]
    assert not render.interface_mask(snap).any()


def test_3d_frames_show_the_xz_slab_through_the_centre():
    snap = snapshot(dim=3)
    keep = render.view_mask(snap, DX)
    assert np.all(np.abs(snap["x"][keep, 1]) < DX) and 0 < keep.sum() < len(keep) / 5
    pixels = render.FramePainter(snap, DX).paint(snap, "3D", arrows=True)
    assert colour_fraction(pixels, render.PHASE_COLOURS[1]) > 0.03


def test_frame_text_names_time_parameters_and_deformation():
    text = render.frame_text(snapshot(t=1.25), "shear_drop 2D", {"Ca": 0.2, "Pe_s": 10, "beta": 1 / 3}, 0.21)
    assert text.split("    ") == ["shear_drop 2D", "t = 1.250", "Ca = 0.2", "Pe_s = 10", "β = 0.333", "D = 0.210"]
    clean = render.frame_text(snapshot(t=1.0), "", {"Ca": 0.2, "gamma0": 0.0, "Pe_s": 10, "beta": 0.3})
    assert clean == "t = 1.000    Ca = 0.2"
    assert "Γ0 = 1" in render.frame_text(snapshot(), "", {"gamma0": 1.0, "Pe_s": 10})


def test_frame_writer_takes_frames_at_frame_times_and_makes_movies(tmp_path):
    writer = FrameWriter(tmp_path, n_frames=4, t_end=0.3, dx=DX, title="test", params={"Ca": 0.2}, vtk=True,
                         gif=True, arrows=True, velocity_scale=1.6)
    calls = []

    def snap_at(t):
        return lambda: calls.append(t) or snapshot(t=t, gamma=True)

    for t in np.arange(0, 0.3001, 0.025):  # steps of 0.025: frames due at 0, 0.1, 0.2, 0.3
        writer.maybe_write(t, snap_at(t), {"D": 0.1})
    done = writer.finish()
    assert np.allclose(calls, [0, 0.1, 0.2, 0.3]) and done["frames"] == 4 and writer.seconds > 0
    movie = iio.imread(tmp_path / "movie.mp4", index=...)
    assert movie.shape == (4, render.FRAME_PX[1], render.FRAME_PX[0], 3)
    gif = iio.imread(tmp_path / "movie.gif", index=...)
    assert gif.shape[0] == 4 and gif.shape[1:3] == (render.FRAME_PX[1] // 2, render.FRAME_PX[0] // 2)
    times = [t for t, _ in read_pvd(tmp_path / "particles.pvd")]
    assert np.allclose(times, [0, 0.1, 0.2, 0.3])


def test_png_series_to_gif(tmp_path):
    pngs = []
    for k in range(3):
        pngs.append(tmp_path / f"{k}.png")
        picture(snapshot(t=k), DX, pngs[-1], f"t = {k}")
    write_gif(pngs, tmp_path / "m.gif", shrink=4)
    assert iio.imread(tmp_path / "m.gif", index=...).shape[:3] == (3, render.FRAME_PX[1] // 4, render.FRAME_PX[0] // 4)


@pytest.mark.parametrize("dim", [2, 3])
def test_vtp_and_pvd_load_back_with_the_fields(tmp_path, dim):
    snap = snapshot(dim=dim, gamma=True)
    write_vtp(snap, tmp_path / "a.vtp")
    write_pvd(tmp_path / "s.pvd", [(0.5, "a.vtp")])
    [(t, path)] = read_pvd(tmp_path / "s.pvd")
    mesh = pv.read(path)
    assert t == 0.5 and mesh.n_points == len(snap["x"])
    for name in ("velocity", "phase", "kind", "gamma", "pressure", "density", "has_normal"):
        assert name in mesh.point_data, name
    points, velocity = np.asarray(mesh.points), np.asarray(mesh.point_data["velocity"])
    assert points.shape[1] == velocity.shape[1] == 3
    assert np.allclose(points[:, [0, 2]], snap["x"][:, [0, -1]])  # x stays x, z stays z
    if dim == 2:
        assert np.all(points[:, 1] == 0)
    assert np.allclose(velocity[:, 0], snap["v"][:, 0])
    assert np.allclose(mesh.point_data["gamma"], snap["gamma"])
    reader = pv.get_reader(tmp_path / "s.pvd")  # ParaView's collection format
    assert np.allclose(reader.time_values, [0.5])


def test_diagnostics_plot_prefers_deformation_and_gamma_max(tmp_path):
    csv = tmp_path / "d.csv"
    csv.write_text("step,t,kinetic_energy,max_speed,D,gamma_max\n0,0,0,0,0,1\n10,0.1,1,2,0.05,1.2\n")
    assert plots.plot_diagnostics(csv, tmp_path / "d.png") == ["D", "gamma_max"]
    csv.write_text("step,t,D,gamma_max,gamma_max_smooth,beta\n0,0,0,1,1,0.3333\n10,0.1,0.05,9.5,1.3,0.3333\n")
    assert plots.plot_diagnostics(csv, tmp_path / "s.png") == ["D", "gamma_max_smooth"]  # not the spiky one
    csv.write_text("step,t,kinetic_energy,max_speed\n0,0,0,0\n10,0.1,1,2\n")
    assert plots.plot_diagnostics(csv, tmp_path / "e.png") == ["kinetic_energy", "max_speed"]
    assert iio.imread(tmp_path / "e.png").std() > 10
