"""benchmarks/gpu_campaign.py on the CPU: the tiny dry run of every stage, a case past its timeout, and --plan.

The campaign runs as on a device machine, where pyvista and vtk are not installed: a blocker package on
PYTHONPATH makes any import of them fail, so the --no-render runs and the campaign's own pictures must do without.
"""
import json
import os

import pytest

from launch import ENV, ROOT, python
from pictures import not_blank

SCRIPT = ROOT / "benchmarks" / "gpu_campaign.py"
CASES = ("fig2-clean", "fig2-surfactant", "fig7-tipstreaming")


def campaign(tmp_path, *args, timeout=150):
    blocked = tmp_path / "blocked"
    for name in ("pyvista", "vtk"):
        (blocked / name).mkdir(parents=True, exist_ok=True)
        (blocked / name / "__init__.py").write_text(f"raise ImportError('{name} is not on the device machine')\n")
    env = dict(ENV, TI_CPU_MAX_NUM_THREADS="1", PYTHONPATH=str(blocked) + os.pathsep + ENV["PYTHONPATH"])
    return python(SCRIPT, *args, env=env, timeout=timeout)


@pytest.fixture(scope="module")
def dry_run(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("gpu_campaign")
    done = campaign(tmp, "--arch", "cpu", "--tiny", "--out", str(tmp / "out"), "--work", str(tmp / "work"))
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    return tmp / "out", json.loads((tmp / "out" / "campaign.json").read_text()), done.stdout


@pytest.mark.slow
def test_dry_run_records_every_stage(dry_run):
    out, record, _ = dry_run
    for key in ("command", "commit", "source_sha256", "arch", "device", "tiny", "budget_s", "wall_s", "plans",
                "throughput", "cases", "backends"):
        assert key in record, key
    assert record["arch"] == "cpu" and record["tiny"] and record["device"]["name"]
    assert record["wall_s"] < record["budget_s"]
    assert not record["errors"] and not record["warnings"]
    assert {r["precision"] for r in record["throughput"]} == {"f32", "f64"}
    for r in record["throughput"]:
        assert r["status"] == "ok" and r["backend"] == "x64"
        assert r["particle_steps_per_s"] > 0 and r["ms_per_step"] > 0 and r["ratio_step_to_density_pass"] > 0
    assert [r["case"] for r in record["cases"]] == list(CASES)
    for r in record["cases"]:
        assert r["status"] == "ok" and r["backend"] == "x64" and r["particle_steps_per_s"] > 0
        assert r["t_reached"] >= 0.15 - 1e-9 and "D_mean" in r["table"] and r["diagnostics"]["t"]
    assert set(record["backends"]) == {"x64"}
    assert "initial" in record["plans"] and len(record["plans"]) == 1 + len(CASES)  # re-planned before each case


@pytest.mark.slow
def test_dry_run_writes_tables_and_pictures(dry_run):
    out, _, stdout = dry_run
    md = (out / "campaign.md").read_text()
    assert "## Throughput" in md and "## Paper cases" in md and all(c in md for c in CASES)
    for name in ("throughput.png", "cases.png", "final_states.png"):
        assert not_blank(out / name), name
    assert len(list(out.iterdir())) <= 8  # what a device's $OUT sends back
    assert "gpu_campaign plan" in stdout


@pytest.mark.slow
def test_case_past_its_timeout_is_reported_with_its_diagnostics(tmp_path):
    done = campaign(tmp_path, "--arch", "cpu", "--tiny", "--cases", "fig2-clean", "--sizes", "0", "--t-end", "5",
                    "--case-timeout-s", "12", "--out", str(tmp_path / "out"), "--work", str(tmp_path / "work"))
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    (case,) = json.loads((tmp_path / "out" / "campaign.json").read_text())["cases"]
    assert case["status"] == "timeout" and case["timed_out"]
    assert case["summary"]["status"] == "interrupted"  # SIGTERM: the run wrote its summary and checkpoint
    assert 0 <= case["t_reached"] < 5 and case["diagnostics"]["t"]


def test_plan_lists_every_job_with_an_estimate(tmp_path):
    done = campaign(tmp_path, "--plan", "--out", str(tmp_path), timeout=60)  # GPU campaign, no earlier record
    assert done.returncode == 0, done.stderr[-2000:]
    assert "ASSUMED" in done.stdout  # nothing measured: the rates are the targets
    rows = [line for line in done.stdout.splitlines() if line.startswith("| throughput") or line.startswith("| case")]
    assert sum(r.startswith("| throughput") for r in rows) == 6  # 0.25 M, 1 M, 4 M particles x f32, f64
    assert any("R/dx=40" in r for r in rows) and all(any(c in r for r in rows) for c in CASES)
    for r in rows:
        assert float(r.split("|")[7]) > 0  # estimate s
    assert not (tmp_path / "campaign.json").exists()  # --plan runs and writes nothing


def test_tiny_budget_drops_cases(tmp_path):
    roomy = campaign(tmp_path, "--plan", "--arch", "cpu", "--tiny", "--out", str(tmp_path), timeout=60)
    tight = campaign(tmp_path, "--plan", "--arch", "cpu", "--tiny", "--budget-s", "20", "--out", str(tmp_path),
                     timeout=60)
    assert roomy.returncode == 0 and tight.returncode == 0, roomy.stderr[-2000:] + tight.stderr[-2000:]
    cases = lambda text: [line for line in text.splitlines() if line.startswith("| case")]  # noqa: E731
    assert len(cases(roomy.stdout)) == 3 and not any("dropped" in line for line in cases(roomy.stdout))
    assert len(cases(tight.stdout)) == 3 and all("dropped" in line for line in cases(tight.stdout))


@pytest.mark.slow
def test_map_stage_runs_a_sweep_spec_and_returns_its_map(tmp_path):
    """--map SPEC (stage 4) alone: the sweep's cases run in the work folder, the record carries their rows with
    a regime each, and map.png comes back in --out; also planned with an estimate per case."""
    spec = tmp_path / "tiny-map.toml"
    spec.write_text('preset = "fig7-tipstreaming"\ndim = 3\nres = 3\nt_end = 0.05\narch = "cpu"\n[set]\n'
                    'half_y = true\nLx = 6\n[derive]\nalpha_hat_ratio = "1 / (1 - beta * gamma0)"\n'
                    "[axes]\nPe_s = [1, 100]\n")
    args = ("--arch", "cpu", "--tiny", "--sizes", "0", "--cases", "", "--map", str(spec), "--out",
            str(tmp_path / "out"), "--work", str(tmp_path / "work"))
    plan = campaign(tmp_path, *args, "--plan", timeout=60)
    assert plan.returncode == 0, plan.stderr[-2000:]
    assert sum(line.startswith("| map | Pe_s=") for line in plan.stdout.splitlines()) == 2
    done = campaign(tmp_path, *args, timeout=240)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    record = json.loads((tmp_path / "out" / "campaign.json").read_text())
    rows = record["map"]["rows"]
    assert [r["case"] for r in rows] == ["Pe_s=1", "Pe_s=100"] and not record["map"]["timed_out"]
    assert all(r["status"] == "ok" and r["regime"] == "steady" for r in rows)
    assert not_blank(tmp_path / "out" / "map.png")
    assert "## Map" in (tmp_path / "out" / "campaign.md").read_text()
