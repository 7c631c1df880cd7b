"""Reproducibility check for optimisations: snapshot() after N steps on small scenes, saved or compared.

    python benchmarks/snapshot_check.py save DIR      # before a change
    python benchmarks/snapshot_check.py compare DIR   # after it: bitwise equality, else the largest difference

Each case runs in its own process (one ti.init per process). The cases cover 2D and 3D, walls, periodic
axes, the mirror axis (3D shear_drop: images 1 and 2), viscosity contrast, f64 and f32.
"""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

CASES = {
    "shear_drop-2d-f64": ("shear_drop", 2, 10, "f64", {"viscosity_ratio": 3.0, "density_ratio": 2.0}),
    "shear_drop-2d-f32": ("shear_drop", 2, 10, "f32", {}),
    "shear_drop-3d-f64": ("shear_drop", 3, 5, "f64", {"Lx": 3.0, "Ly": 3.0, "Lz": 3.0}),
    "couette-2d-f64": ("couette", 2, 10, "f64", {"viscosity_ratio": 2.0}),
    "couette-3d-periodic-f64": ("couette", 3, 6, "f64", {"y_boundary": "periodic", "Lx": 1.5, "Ly": 1.5, "Lz": 2.0}),
}
STEPS = 50


def run_case(name, path):
    from tisph.model.numerics import derive_from
    from tisph.scenes import SCENES
    from tisph.sph.solver import Solver, init_taichi

    scene_name, dim, res, precision, overrides = CASES[name]
    init_taichi("cpu", precision)
    scene = SCENES[scene_name]
    values = scene.resolve(overrides)
    setup = scene.build(values, dim, res)
    sim = Solver(setup, derive_from(setup, values), values["density_error_bound"])
    for _ in range(STEPS):
        sim.step()
    snap = sim.snapshot()
    np.savez(path, **{k: np.asarray(v) for k, v in snap.items()})


def main():
    if sys.argv[1] == "case":
        return run_case(sys.argv[2], sys.argv[3])
    mode, out = sys.argv[1], Path(sys.argv[2])
    out.mkdir(parents=True, exist_ok=True)
    worst = {}
    for name in CASES:
        target = out / f"{name}.npz" if mode == "save" else out / f"{name}.new.npz"
        subprocess.run([sys.executable, __file__, "case", name, str(target)], check=True)
        if mode == "compare":
            ref, new = np.load(out / f"{name}.npz"), np.load(target)
            diffs = {k: float(np.max(np.abs(ref[k].astype(float) - new[k].astype(float)))) for k in ref.files}
            same = all(np.array_equal(ref[k], new[k]) for k in ref.files)
            worst[name] = "bitwise identical" if same else diffs
            print(name, worst[name], flush=True)
    if mode == "compare":
        print(json.dumps(worst, indent=1))
        return 0 if all(v == "bitwise identical" for v in worst.values()) else 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
