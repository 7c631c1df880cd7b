"""Frames during a run, from snapshots at frame times only: PNGs (frames/frame_NNNN.png) streamed into
movie.mp4, optionally movie.gif, and optionally VTK (vtk/frame_NNNN.vtp listed in particles.pvd).

Frame k of n is taken at the first step with t >= k t_end / (n - 1), k = 0 .. n-1 (the first at
t = 0, the last at t_end). All time spent on frames (snapshot, drawing, encoding) is counted in `seconds`, so the
run can report rendering's share of its wall time (finish() is timed by the caller).
"""
from __future__ import annotations

import os
import time
from pathlib import Path

import imageio.v2 as imageio
import numpy as np

from tisph.output import plots, render

MOVIE_FPS = 10
GIF_SHRINK = 2  # gif frames at half the PNG size: a movie of a few hundred kB


def painter_for(snap: dict, dx: float, half_y=None):
    """The painter of a snapshot's frames: 2D render.FramePainter (the x-z plane); 3D render3d.Frame3DPainter
    (drop surface, particles, x-z slice), mirroring a half box (scene parameter half_y) in y = 0."""
    if snap["x"].shape[1] == 3:
        from tisph.output import render3d

        return render3d.Frame3DPainter(snap, dx, half_y=half_y)
    return render.FramePainter(snap, dx)


def picture(snap: dict, dx: float, path=None, text: str = "", half_y=None, **options) -> np.ndarray:
    """One snapshot as a frame (options as for the painter's paint), written as a PNG when path is given;
    returns the pixels."""
    painter = painter_for(snap, dx, half_y)
    pixels = painter.paint(snap, text, **options)
    if hasattr(painter, "close"):  # the 3D painter holds offscreen plotters
        painter.close()
    if path is not None:
        render.write_png(path, pixels)
    return pixels


def render_final(snap: dict, prep, path):
    """The last state as a PNG, the same picture as the run's frames (phase colours, walls grey, Gamma on the
    interface when present; 3D: drop surface, cut-open particles, x-z slice through the drop centre)."""
    text = render.frame_text(snap, f"{prep.scene.name} {prep.setup.dim}D", prep.values)
    picture(snap, prep.setup.dx, path, text, prep.values.get("half_y"))


class FrameWriter:
    def __init__(self, out, n_frames: int, t_end: float, dx: float, title: str = "", params: dict | None = None,
                 pictures: bool = True, vtk: bool = False, gif: bool = False, arrows: bool = False,
                 velocity_scale: float | None = None, interval: float | None = None):
        self.out, self.n_frames, self.dx = Path(out), n_frames, dx
        self.interval = interval or t_end / max(n_frames - 1, 1)
        if interval:  # a resumed run keeps its frame spacing up to the new end time
            self.n_frames = int(t_end / interval + 1e-9) + 1
        self.title, self.params = title, params or {}
        self.pictures, self.vtk, self.gif, self.arrows = pictures, vtk, gif, arrows
        self.velocity_scale = velocity_scale
        self.count, self.seconds, self.pngs, self.vtk_entries = 0, 0.0, [], []
        self.movie, self.painter, self.gamma_hi = None, None, None
        if pictures:
            (self.out / "frames").mkdir(parents=True, exist_ok=True)
        if vtk:
            (self.out / "vtk").mkdir(parents=True, exist_ok=True)

    @classmethod
    def for_run(cls, prep):
        """The writer a prepared run asks for (RunRequest.frames, render, vtk, gif, arrows), or None."""
        req, st = prep.request, prep.setup
        if not req.frames or not (req.render or req.vtk):
            return None
        return cls(prep.out, req.frames, req.t_end, st.dx, f"{prep.scene.name} {st.dim}D", prep.values,
                   pictures=req.render, vtk=req.vtk, gif=req.gif, arrows=req.arrows,
                   velocity_scale=st.u_wall or None, interval=req.frame_interval)

    def state(self) -> dict:
        """What a checkpoint needs to continue the frames without gaps or duplicates."""
        return {"count": self.count, "interval": self.interval, "gamma_hi": self.gamma_hi,
                "vtk_entries": self.vtk_entries}

    def restore(self, state: dict):
        """Continue after frame state['count'] - 1: later frames on disk are removed, the movie is re-encoded
        from the frames kept."""
        self.count, self.gamma_hi = state["count"], state["gamma_hi"]
        self.vtk_entries = [tuple(e) for e in state["vtk_entries"]]
        for folder, ext in (("frames", "png"), ("vtk", "vtp")):
            for path in sorted((self.out / folder).glob(f"frame_*.{ext}")):
                if int(path.stem.split("_")[1]) >= self.count:
                    path.unlink()
                elif ext == "png":
                    self.pngs.append(path)
        if self.vtk:
            from tisph.io.vtk import write_pvd

            write_pvd(self.out / "particles.pvd", self.vtk_entries)
        for path in self.pngs:
            if self.movie is None:
                self.movie = open_mp4(self.partial_movie)
            self.movie.append_data(np.asarray(imageio.imread(path))[..., :3])

    @property
    def partial_movie(self) -> Path:
        """The movie while it is being written (renamed to movie.mp4 by finish(), so no half movie.mp4)."""
        return self.out / ".tmp.movie.mp4"

    def maybe_write(self, t: float, snapshot, row: dict | None = None) -> bool:
        """Write a frame if t has reached the next frame time; snapshot is called only then."""
        if self.count >= self.n_frames or t < self.count * self.interval - 1e-9 * self.interval:
            return False
        start = time.perf_counter()
        self.write(snapshot(), row or {})
        self.seconds += time.perf_counter() - start
        return True

    def write(self, snap: dict, row: dict):
        name = f"frame_{self.count:04d}"
        if self.pictures:
            self._picture(snap, row, self.out / "frames" / f"{name}.png")
        if self.vtk:
            from tisph.io.vtk import write_pvd, write_vtp

            write_vtp(snap, self.out / "vtk" / f"{name}.vtp")
            self.vtk_entries.append((float(snap["t"]), f"vtk/{name}.vtp"))
            write_pvd(self.out / "particles.pvd", self.vtk_entries)  # valid after every frame
        self.count += 1

    def _picture(self, snap, row, path):
        gamma_range = None
        if "gamma" in snap:  # a colour range that only grows, so colours mean the same along the movie
            hi = render.gamma_limits(snap)[1]
            self.gamma_hi = max(self.gamma_hi or 1.5 * hi, hi)
            gamma_range = (0.0, self.gamma_hi)
        deformation = next((row[c] for c in plots.DEFORMATION_COLUMNS if c in row), None)
        live = {k: row[k] for k in self.params if k in row}  # live edits show on the frames from the next row on
        text = render.frame_text(snap, self.title, {**self.params, **live}, deformation)
        if self.painter is None:
            self.painter = self._painter(snap)
        pixels = self.painter.paint(snap, text, gamma_range, self.arrows, self.velocity_scale)
        tmp = path.with_name(f".tmp.{path.name}")  # atomic: a killed run leaves no half PNG
        render.write_png(tmp, pixels)
        os.replace(tmp, path)
        self.pngs.append(path)
        if self.movie is None:
            self.movie = open_mp4(self.partial_movie)
        self.movie.append_data(pixels)

    def _painter(self, snap):
        return painter_for(snap, self.dx, self.params.get("half_y"))

    def finish(self) -> dict:
        """Close the movie, write the gif; returns what was written (for summary.json)."""
        done = {"frames": self.count}
        if self.movie is not None:
            self.movie.close()
            self.movie = None
            os.replace(self.partial_movie, self.out / "movie.mp4")
            done["movie"] = str(self.out / "movie.mp4")
        if self.gif and self.pngs:
            write_gif(self.pngs, self.out / "movie.gif")
            done["gif"] = str(self.out / "movie.gif")
        if self.vtk_entries:
            done["pvd"] = str(self.out / "particles.pvd")
        return done


def write_gif(pngs, path, shrink: int = GIF_SHRINK, fps: int = MOVIE_FPS):
    """An animated gif of PNG frames, each shrunk by an integer factor, looping."""
    frames = [np.asarray(imageio.imread(p))[::shrink, ::shrink, :3] for p in pngs]
    imageio.mimsave(path, frames, duration=1000 / fps, loop=0)


def open_mp4(path, fps: int = MOVIE_FPS):
    """An H.264 writer (imageio-ffmpeg) taking (height, width, 3) uint8 frames of one size."""
    return imageio.get_writer(path, fps=fps, codec="libx264", quality=7, pixelformat="yuv420p",
                              macro_block_size=16)
