"""VTK output for ParaView: one PolyData file (.vtp) per frame and a .pvd series file that lists them by time.

Points are 3D: a 2D run (the paper's x-z plane) is written at y = 0, so x and z keep their meaning. Point data:
velocity (vector), phase, kind (0 fluid, 1 wall), pressure, density, and every other per-particle array the
snapshot carries (gamma, normal_mag, interface, ... once the solver has them).
"""
from __future__ import annotations

from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

from tisph.io import rundir

RENAMED = {"v": "velocity", "p": "pressure", "rho": "density", "acc": "acceleration", "vol": "volume"}


def as_3d(a: np.ndarray) -> np.ndarray:
    """(N, 2) x-z vectors become (N, 3) with y = 0; (N, 3) stay."""
    a = np.asarray(a, float)
    if a.shape[1] == 3:
        return a
    return np.column_stack([a[:, 0], np.zeros(len(a)), a[:, 1]])


def polydata(snap: dict):
    """The snapshot as a pyvista PolyData of points (one vertex cell each) with point data."""
    import pyvista as pv

    n = len(snap["x"])
    mesh = pv.PolyData(as_3d(snap["x"]))
    for key, value in snap.items():
        value = np.asarray(value)
        if key == "x" or value.ndim == 0 or len(value) != n:
            continue
        if value.dtype == bool:
            value = value.astype(np.uint8)
        mesh.point_data[RENAMED.get(key, key)] = as_3d(value) if value.ndim == 2 else value
    mesh.field_data["time"] = np.array([float(snap["t"])])
    return mesh


def write_vtp(snap: dict, path) -> Path:
    path = Path(path)
    polydata(snap).save(path, binary=True)
    return path


def write_pvd(path, entries):
    """A ParaView collection: entries = [(time, file relative to the .pvd), ...]; written atomically."""
    lines = ['<?xml version="1.0"?>',
             '<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">', "  <Collection>"]
    lines += [f'    <DataSet timestep="{t:.9g}" group="" part="0" file={quoteattr(str(f))}/>' for t, f in entries]
    lines += ["  </Collection>", "</VTKFile>", ""]
    rundir.atomic_write(Path(path), "\n".join(lines))


def read_pvd(path) -> list[tuple[float, Path]]:
    """(time, absolute file) for each data set of a .pvd file."""
    import xml.etree.ElementTree as ET

    root = ET.parse(path).getroot()
    base = Path(path).parent
    return [(float(d.get("timestep")), base / d.get("file")) for d in root.iter("DataSet")]
