"""Couette start-up against the exact Fourier series, and the steady layered profile (couette.py).

Box Lx = 1 (Ly = 0.5 with mirror planes, 1 with periodic y), Lz = 2, res 10 (dx = h = 0.1), Re = 1 (nu = 1),
u_wall = 1. The start-up is compared at t = 0.125 (nu t / H^2 = 0.031, as t = 0.5 in the default
Lz = 4 box), where the transient is still large (its slowest mode is at exp(-1.23) = 0.29), and at
steady state in 2D (slowest mode at exp(-nu (2 pi / H)^2 t) < 1e-5 for t >= 1.2).
Errors: relative L2 of u_x over the fluid particles (Couette.profile_error). Tolerances are the measured
values with a margin of about 2 (measured values next to each).
"""
import numpy as np
import pytest

from builders import couette_solver, scene_setup, scene_solver
from tisph.app.run import RunRequest, run

T_STARTUP = 0.125


def advance(sim, t_end):
    while sim.t < t_end - 1e-12:
        sim.step()


def startup_error(scene, sim):
    return scene.profile_error(sim.snapshot(), lambda z: scene.exact(sim, z))


def test_couette_startup_and_steady_2d(ti_cpu):
    scene, sim = couette_solver(2, Lz=2.0)
    advance(sim, T_STARTUP)
    err_startup = startup_error(scene, sim)
    advance(sim, 1.2)
    err_steady = startup_error(scene, sim)
    steady = scene.metrics(sim, {}, [])["steady_l2_error"]  # against the linear profile
    print(f"2D start-up error at t = {T_STARTUP}: {err_startup:.3e}; at t = {sim.t:.3f}: {err_steady:.3e}, "
          f"against the linear profile {steady:.3e}")
    assert err_startup < TOL["2d-startup"]
    assert err_steady < TOL["2d-steady"]  # against the exact series at t = 1.2 (measured 1.63e-3)
    assert steady < TOL["2d-steady"]
    assert sim.measure()["density_error_max"] < 0.01


@pytest.mark.parametrize("y_boundary, Ly", [("mirror", 0.5), ("periodic", 1.0)])
def test_couette_startup_3d(ti_cpu, y_boundary, Ly):
    scene, sim = couette_solver(3, Lz=2.0, Ly=Ly, y_boundary=y_boundary)
    advance(sim, T_STARTUP)
    err = startup_error(scene, sim)
    v = sim.snapshot()["v"][sim.snapshot()["kind"] == 0]
    print(f"3D {y_boundary}: start-up error at t = {sim.t:.4f}: {err:.3e}, max |v_y| = {np.abs(v[:, 1]).max():.2e}")
    assert err < TOL[f"3d-{y_boundary}"]
    assert np.abs(v[:, 1]).max() < 1e-10  # a y-uniform flow stays y-uniform (mirror planes and periodic y)


def test_layered_couette_steady(ti_cpu):
    """Two layers, eta_upper / eta_lower = 10 (Re = 1 refers to the lower layer): piecewise-linear profile
    with equal shear stress. Lz = 1: time scale Lz^2 / nu_min = 1, the error reaches its floor by t ~ 0.1
    (measured); dt is set by the upper layer's viscous limit 0.125 h^2 / nu_max (3200 steps to t = 0.4)."""
    scene, sim = couette_solver(2, Lz=1.0, viscosity_ratio=10.0)
    assert sim.viscosity_contrast
    advance(sim, 0.4)
    err = startup_error(scene, sim)  # exact() is the layered steady profile for two phases
    print(f"layered steady error at t = {sim.t:.3f}: {err:.3e}")
    assert err < TOL["layered"]


def test_couette_through_runner(ti_cpu, tmp_path):
    """The full run path (RunRequest -> prepare -> Runner -> summary.json), default box Lz = 4, t = 0.5."""
    code, summary = run(RunRequest("couette", dim=2, t_end=0.5, out=str(tmp_path / "out"), render=False,
                                   quiet=True, output_interval=0.5))
    assert code == 0 and summary["status"] == "ok"
    print(f"runner: profile_l2_error at t = {summary['t']:.4f}: {summary['profile_l2_error']:.3e}")
    assert summary["profile_l2_error"] < TOL["runner"]
    assert {"config.json", "diagnostics.csv", "summary.json"} <= {p.name for p in (tmp_path / "out").iterdir()}


# measured (f64, cpu): 2d-startup 4.70e-3, 2d-steady 1.64e-3, 3d-mirror 2.77e-3, 3d-periodic 2.77e-3,
# layered 3.7e-3 .. 6.6e-3 (acoustic oscillation in t = 0.1 .. 1), runner (Lz = 4, t = 0.5) 2.83e-3
TOL = {"2d-startup": 1e-2, "2d-steady": 4e-3, "3d-mirror": 6e-3, "3d-periodic": 6e-3, "layered": 1.5e-2,
       "runner": 6e-3}


def test_shear_drop_linear_start_is_the_steady_couette_flow(ti_cpu):
    """shear_drop with initial_flow = linear starts from v_x = G z (G = 1) and, with a drop of the bulk's
    viscosity and density, stays at that profile away from the drop: the walls carry no start-up transient
    (initial_flow = rest starts a Fourier transient that decays over ~Lz^2/(pi^2 nu)). res 5, Lx = 3, Lz = 4,
    Re = 1, to t = 0.15, relative L2 of u_x - z over |z| > 1.5. Measured: rest 0.37 (the start-up transient),
    linear 3.9e-3 (the drop's disturbance)."""
    from tisph.model.setup import FLUID

    errors = {}
    for start in ("linear", "rest"):
        _, values, st = scene_setup("shear_drop", 2, 5, initial_flow=start, Lx="3")
        fluid = st.kind == FLUID
        if start == "linear":
            assert np.array_equal(st.v[fluid, 0], st.x[fluid, 1]) and not st.v[:, 1].any()
        sim = scene_solver(st, values)
        while sim.t < 0.15 - 1e-12:
            sim.step()
        snap = sim.snapshot()
        far = (snap["kind"] == FLUID) & (np.abs(snap["x"][:, 1]) > 1.5)
        z, u = snap["x"][far, 1], snap["v"][far, 0]
        errors[start] = float(np.sqrt(np.mean((u - z) ** 2) / np.mean(z**2)))
    print(errors)
    assert errors["linear"] < 0.01
    assert errors["rest"] > 0.2
