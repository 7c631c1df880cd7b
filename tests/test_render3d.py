"""3D frames from synthetic snapshots (no solver): the extracted drop surface, its Gamma colouring, half box
mirroring, and the composed frame (surface, particles, x-z slice)."""
import time

import imageio.v3 as iio
import numpy as np
import pytest

from pictures import not_blank
from tisph.output import movie, render, render3d
from tisph.output.movie import FrameWriter

DX = 0.1
AXES = np.array([1.3, 0.8, 0.7])  # the ellipsoid's semi-axes along x, y, z
BOX = (4.0, 2.4, 3.0)


def ellipsoid(dx=DX, half=False, jitter=0.0, gamma=True, seed=0, box=BOX):
    """A lattice shear box (walls at |z| > Lz/2 - 3 dx) with an ellipsoidal drop, interface particles
    (|f - 1| min(AXES) < 1.6 dx, f the ellipsoid's level function) carrying Gamma = 1 + x / (2 a)."""
    lo_y = 0.0 if half else -box[1] / 2
    axes = [np.arange(-box[0] / 2 + dx / 2, box[0] / 2, dx), np.arange(lo_y + dx / 2, box[1] / 2, dx),
            np.arange(-box[2] / 2 + dx / 2, box[2] / 2, dx)]
    x = np.stack([g.ravel() for g in np.meshgrid(*axes, indexing="ij")], axis=1)
    if jitter:
        x = x + jitter * dx * np.random.default_rng(seed).standard_normal(x.shape)
        if half:
            x[:, 1] = np.abs(x[:, 1])
    kind = (np.abs(x[:, 2]) > box[2] / 2 - 3 * dx).astype(np.int32)
    f = np.linalg.norm(x / AXES, axis=1)
    phase = ((f < 1) & (kind == 0)).astype(np.int32)
    v = np.zeros_like(x)
    v[:, 0] = x[:, 2]
    v[:, 1] = 0.1 * x[:, 1]
    snap = {"x": x, "v": v, "phase": phase, "kind": kind, "vol": np.full(len(x), dx**3), "t": 0.5, "step": 3}
    if gamma:
        iface = (np.abs(f - 1) * AXES.min() < 1.6 * dx) & (kind == 0)
        snap["has_normal"] = iface.astype(np.int32)
        snap["gamma"] = np.where(iface, 1 + 0.5 * x[:, 0] / AXES[0], 0.0)
    return snap


def semi_axes(surface):
    b = np.asarray(surface.bounds).reshape(3, 2)
    return b, (b[:, 1] - b[:, 0]) / 2


@pytest.mark.parametrize("jitter", [0.0, 0.15])
def test_surface_matches_the_ellipsoid(jitter):
    surface = render3d.drop_surface(ellipsoid(jitter=jitter), DX)
    bounds, semi = semi_axes(surface)
    assert np.all(np.abs(semi - AXES) < DX), semi
    assert np.all(np.abs(bounds.mean(axis=1)) < DX / 2)
    # every vertex close to the ellipsoid: |f - 1| min(a) within dx
    f = np.linalg.norm(np.asarray(surface.points) / AXES, axis=1)
    assert np.max(np.abs(f - 1)) * AXES.min() < DX


def test_surface_carries_gamma_with_the_synthetic_range():
    surface = render3d.drop_surface(ellipsoid(), DX)
    gamma = surface.point_data["gamma"]
    assert abs(gamma.min() - 0.5) < 0.1 and abs(gamma.max() - 1.5) < 0.1
    # and the pattern: Gamma grows with x as on the particles
    x = np.asarray(surface.points)[:, 0]
    assert np.corrcoef(x, gamma)[0, 1] > 0.99
    assert "gamma" not in render3d.drop_surface(ellipsoid(gamma=False), DX).point_data


def test_half_box_is_mirrored_into_a_full_surface():
    half = ellipsoid(half=True)
    assert render3d.is_half_y(half) and not render3d.is_half_y(ellipsoid())
    full = render3d.mirror_y(half)
    assert len(full["x"]) == 2 * len(half["x"])
    assert np.allclose(full["x"][len(half["x"]):, 1], -half["x"][:, 1])
    assert np.allclose(full["v"][len(half["x"]):, 1], -half["v"][:, 1])
    assert np.array_equal(full["gamma"][len(half["x"]):], half["gamma"])
    bounds, semi = semi_axes(render3d.drop_surface(half, DX))
    assert np.all(np.abs(semi - AXES) < DX) and bounds[1, 0] < -AXES[1] + DX
    # no mirror asked for: only the y >= 0 half (closed a little beyond the last particles)
    bounds, _ = semi_axes(render3d.drop_surface(half, DX, half_y=False))
    assert bounds[1, 0] > -3 * DX


def test_surface_of_100k_particles_takes_a_couple_of_seconds():
    snap = ellipsoid(dx=0.055, jitter=0.1, box=(4.0, 2.0, 2.6))
    assert len(snap["x"]) > 100_000
    start = time.perf_counter()
    surface = render3d.drop_surface(snap, 0.055)
    seconds = time.perf_counter() - start
    print(f"\ndrop surface of {len(snap['x'])} particles: {seconds:.2f} s, {surface.n_points} vertices")
    assert np.all(np.abs(semi_axes(surface)[1] - AXES) < 0.055)
    assert seconds < 15.0  # about 1 s of CPU time; generous for a loaded machine


def frame_regions(pixels):
    """The surface panel, the particle panel and the slice panel of a frame."""
    title = render3d.TITLE_PX
    sw, sh = render3d.SURFACE_PX
    pw, ph = render3d.PARTICLES_PX
    return pixels[title:, :sw], pixels[title:title + ph, sw:], pixels[title + ph:, sw:]


def colour_count(pixels):
    return len(np.unique(pixels.reshape(-1, 3) // 8, axis=0))


def viridis_fraction(pixels, tol=40):
    """Pixels close to some colour of the viridis map (shading darkens, hence the loose tolerance)."""
    from matplotlib import colormaps

    lut = np.round(255 * colormaps[render.GAMMA_CMAP](np.linspace(0, 1, 32))[:, :3]).astype(int)
    p = pixels.reshape(-1, 3).astype(int)[::7]
    d = np.abs(p[:, None, :] - lut[None]).max(axis=-1).min(axis=1)
    grey = np.ptp(p, axis=1) < 20
    return float(np.mean((d < tol) & ~grey))


@pytest.fixture(scope="module")
def gamma_frame(tmp_path_factory):
    path = tmp_path_factory.mktemp("r3d") / "frame.png"
    snap = ellipsoid(half=True, jitter=0.12)
    start = time.perf_counter()
    pixels = movie.picture(snap, DX, path, "synthetic ellipsoid", velocity_scale=1.5)
    print(f"\n3D frame ({len(snap['x'])} particles, mirrored to {2 * len(snap['x'])}): "
          f"{time.perf_counter() - start:.2f} s (first frame, includes the EGL start)")
    return path, pixels


def test_frame_is_not_blank_and_shows_all_panels(gamma_frame):
    path, pixels = gamma_frame
    assert pixels.shape == (render3d.FRAME_PX[1], render3d.FRAME_PX[0], 3)
    assert iio.imread(path).shape[:2] == pixels.shape[:2]
    surface, particles, slab = frame_regions(pixels)
    for panel in (surface, particles, slab):
        assert panel.std() > 15
        assert colour_count(panel) > 60
    assert viridis_fraction(surface) > 0.05  # the Gamma-coloured drop
    assert viridis_fraction(particles) > 0.02  # the Gamma-coloured interface particles
    drop = np.all(np.abs(particles.astype(int) - np.round(255 * render.PHASE_COLOURS[1])) < 50, axis=-1)
    assert drop.mean() > 0.01  # the cut open drop's inner particles


def test_clean_drop_is_drawn_in_the_drop_colour():
    snap = ellipsoid(gamma=False)
    start = time.perf_counter()
    pixels = render3d.Frame3DPainter(snap, DX).paint(snap, "clean")
    print(f"\n3D frame, clean drop ({len(snap['x'])} particles): {time.perf_counter() - start:.2f} s")
    surface, _, _ = frame_regions(pixels)
    assert viridis_fraction(surface) < 0.01  # no Gamma, no colour bar
    red = surface[..., 0].astype(int) - surface[..., 2].astype(int) > 60
    assert red.mean() > 0.05


def test_frame_writer_uses_the_3d_frames_for_3d_runs(tmp_path):
    writer = FrameWriter(tmp_path, n_frames=2, t_end=1.0, dx=DX, title="shear_drop 3D", params={"half_y": True})
    snap = ellipsoid(half=True)
    start = time.perf_counter()
    for t in (0.0, 1.0):
        assert writer.maybe_write(t, lambda: snap | {"t": t})
    per_frame = (time.perf_counter() - start) / 2
    print(f"\nFrameWriter, 3D: {per_frame:.2f} s per frame (PNG and mp4 included)")
    assert isinstance(writer.painter, render3d.Frame3DPainter) and writer.painter.half_y
    done = writer.finish()
    movie_frames = iio.imread(tmp_path / "movie.mp4", index=...)
    assert done["frames"] == 2 and movie_frames.shape[0] == 2 and not_blank(movie_frames[-1])
    first = iio.imread(tmp_path / "frames" / "frame_0000.png")
    assert first.shape[:2] == (render3d.FRAME_PX[1], render3d.FRAME_PX[0]) and not_blank(first)


def test_final_picture_of_a_3d_run_is_the_3d_frame(tmp_path):
    """final.png of a 3D run is the 3D frame (surface, cut-open particles, slice through the mirror plane of a
    half box), not the 2D painter's slab about the median y (which misses a half box's drop centre)."""
    import types

    prep = types.SimpleNamespace(setup=types.SimpleNamespace(dx=DX, dim=3),
                                 scene=types.SimpleNamespace(name="shear_drop"), values={"half_y": True, "Ca": 0.4})
    movie.render_final(ellipsoid(half=True) | {"t": 1.0}, prep, tmp_path / "final.png")
    pixels = iio.imread(tmp_path / "final.png")[..., :3]
    assert pixels.shape[:2] == (render3d.FRAME_PX[1], render3d.FRAME_PX[0])
    surface, particles, slab = frame_regions(pixels)
    assert viridis_fraction(surface) > 0.05 and slab.std() > 15


def test_a_reused_painter_frames_each_drop_with_its_own_camera():
    """The painter keeps its plotters from frame to frame: a sphere first, then a drop drawn out to 2.5 R,
    whose surface must stay inside the surface panel (white columns at its left end). Before the plotters
    were rendered after the camera move, the second frame kept the first one's close camera and the long
    drop ran off both sides of the panel (as in 3D runs whose drop stretches)."""
    global AXES
    kept = AXES
    try:
        AXES = np.ones(3)
        small = ellipsoid(box=(8.0, 2.4, 3.0))
        AXES = np.array([2.5, 0.6, 0.7])
        long = ellipsoid(box=(8.0, 2.4, 3.0))
    finally:
        AXES = kept
    painter = render3d.Frame3DPainter(small, DX)
    painter.paint(small, "small")
    frame = painter.paint(long, "long")
    panel = frame[render3d.TITLE_PX + 40:-130, : render3d.SURFACE_PX[0]]  # below the label, above the triad
    assert np.all(panel[:, :40] >= 250), "the drop runs off the surface panel"
    assert np.mean(np.any(panel < 250, axis=2)) > 0.05  # and it is drawn
