"""demos/lesson_shear_drop.ipynb, executed as a class would run it (nbclient, kernel python3 of this interpreter),
and the numbers it computes checked against physics and against tisph's benchmarks.

The notebook's last cell prints `LESSON_RESULTS {json}`: everything it measured. About two minutes on one free
CPU core (five small 2D runs, each compiled afresh).
"""
import json

import nbclient
import nbformat
import pytest

from launch import ENV, ROOT

NOTEBOOK = ROOT / "demos" / "lesson_shear_drop.ipynb"
CELL_TIMEOUT = 240  # seconds per cell; the longest (clean drop to t = 11 and its movie) takes ~40 s here
MARKER = "LESSON_RESULTS "


@pytest.fixture(scope="module")
def executed():
    nb = nbformat.read(NOTEBOOK, as_version=4)
    env = {k: v for k, v in ENV.items() if k != "DISPLAY"}
    client = nbclient.NotebookClient(nb, timeout=CELL_TIMEOUT, kernel_name="python3",
                                     resources={"metadata": {"path": str(NOTEBOOK.parent)}})  # cwd: demos/
    client.execute(env=env)  # the kernel's environment; raises CellExecutionError on the first failing cell
    return nb


@pytest.fixture(scope="module")
def results(executed):
    for cell in reversed(executed.cells):
        for out in cell.get("outputs", []):
            text = out.get("text", "")
            if out.get("output_type") == "stream" and MARKER in text:
                return json.loads(text.split(MARKER, 1)[1].splitlines()[0])
    pytest.fail("the notebook printed no LESSON_RESULTS line")


def test_committed_without_outputs():
    nb = nbformat.read(NOTEBOOK, as_version=4)
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert code and all(not c.outputs and c.execution_count is None for c in code)


@pytest.mark.slow
def test_runs_without_errors_and_shows_plots_and_movies(executed):
    outputs = [o for c in executed.cells if c.cell_type == "code" for o in c.outputs]
    assert not [o for o in outputs if o.output_type == "error"]
    images = [o for o in outputs if "image/png" in o.get("data", {})]
    movies = [o for o in outputs if "<video" in o.get("data", {}).get("text/html", "")]
    assert len(images) >= 8 and len(movies) == 3


@pytest.mark.slow
def test_kernel_and_summation_density(results):
    for name, integral in results["kernel_integrals"].items():
        assert integral == pytest.approx(1.0, abs=1e-5), name  # tag K: W integrates to 1
    ks = results["kernel_sum"]
    assert ks["numpy"] == pytest.approx(ks["solver"], rel=1e-9)  # P7: V_i = 1 / sum_j W_ij
    assert ks["numpy"] == pytest.approx(ks["lattice"], rel=0.01)


@pytest.mark.slow
def test_laplace_jump(results):
    """The static drop at R/dx = 10: the jump within 1.5 % of alpha/R (it reads -0.6 %) and the spurious speed
    over the second half (after the start-up kick, as the scene's metric) under 0.5 % of the capillary velocity
    alpha/eta = 10: the bounds of tests/test_interface.py's test_laplace_jump_coarse on the same drop."""
    lap = results["laplace"]
    assert lap["exact"] == 1.0 and abs(lap["rel_error"]) < 0.015
    assert lap["max_spurious_speed"] < 0.005 * 10


@pytest.mark.slow
def test_shear_drop_against_theory(results):
    """D is linear in Ca (Taylor, P13) within 25 %, above the unconfined first-order 2D value D = Ca (the walls 2R
    away and Re = 1 both raise it, docs/validation.md), and at Ca = 0.1 within 15 % of the long benchmark run in
    the same box (benchmarks/results/shear_theory.json)."""
    sh = results["shear"]
    ratio = sh["D_over_Ca"]
    assert 0.75 < ratio["0.1"] / ratio["0.2"] < 1.25
    assert min(ratio.values()) > 1.0
    assert ratio["0.1"] == pytest.approx(sh["benchmark_D_over_Ca"], rel=0.15)
    assert sh["benchmark_unconfined_low_Re"] == pytest.approx(1.0, abs=0.1)


@pytest.mark.slow
def test_surfactant_tips_marangoni_dilution(results):
    s = results["surfactant"]
    assert s["gamma_tip"] > 1.2 * s["gamma_waist"] and s["alpha_tip"] < s["alpha_waist"]
    assert s["D_peak_surfactant"] > s["D_peak_clean"]  # weaker tips: the laden drop stretches more (Figs. 2-3)
    assert s["gamma_mean_final"] < 1.0 and s["mass_drift"] < 1e-10 and s["dilution_max_dev"] < 1e-10
    m = results["marangoni"]
    assert m["D_without"] > m["D_with"] and m["gamma_tip_without"] > m["gamma_tip_with"]


@pytest.mark.slow
def test_tip_streaming(results):
    """Pe_s = 100: the kernel-averaged tip Gamma passes 1/beta (alpha = 0) while the per-particle maximum spikes
    far above it; after sim.set(Pe_s=1) diffusion flattens Gamma towards its (diluted) mean within 1.6 time units."""
    tip = results["tip_streaming"]
    assert tip["gamma_smooth_peak"] > tip["inverse_beta"] and tip["gamma_particle_peak"] > 2 * tip["gamma_smooth_peak"]
    assert tip["t_alpha_zero"] < tip["t_gamma_over_1_beta"] < 4.0
    assert tip["gamma_smooth_final"] < 1.3 * tip["gamma_mean_final"] < 1.3
    assert tip["alpha_min_final_rel"] > 0.5
