"""A small Python API for notebooks: build a scene, step it, change live parameters between steps.

    from tisph import Simulation
    sim = Simulation("shear_drop", dim=2, res=10, gamma0=1.0)
    sim.advance(1.0)            # to t = 1
    sim.set(Ca=0.3, Pe_s=20)    # validated live change, takes effect at the next step
    snap = sim.snapshot()       # numpy arrays
"""
from __future__ import annotations

from tisph.app.run import RunRequest, make_solver, prepare


class Simulation:
    def __init__(self, scene: str | None = None, dim: int = 2, res: int | None = None, preset: str | None = None,
                 arch: str = "cpu", precision: str | None = None, **params):
        req = RunRequest(scene=scene, preset=preset, dim=dim, res=res, arch=arch, precision=precision,
                         overrides={k: str(v) for k, v in params.items()}, out=".")
        self.prep = prepare(req)
        self.backend, self.solver, self.live = make_solver(self.prep)

    @property
    def t(self) -> float:
        return self.solver.t

    def step(self, n: int = 1):
        for _ in range(n):
            self.solver.step()

    def advance(self, t_end: float):
        while self.solver.t < t_end - 1e-12:
            self.solver.step()

    def set(self, **changes) -> dict:
        """Change live parameters (e.g. Ca, Re, Pe_s); InputError if a change is not allowed."""
        return self.live.set(**changes)

    def snapshot(self) -> dict:
        return self.solver.snapshot()

    def diagnostics(self) -> dict:
        """Global measures and the scene's own columns (D, angle_deg, ... for drop scenes)."""
        out = {k: v for k, v in self.solver.measure().items() if k != "momentum"}
        return out | self.prep.scene.columns(self.solver, self.live.values, self.solver.snapshot())
