"""`python -m tisph validate`: the quick table runs, every row within its bound, and a row outside its bound
or a failed run makes the command exit 1."""
import json
import shlex

import pytest

import tisph.studies.validate as validate
from launch import ROOT, tisph


@pytest.mark.slow
def test_quick_table_within_bounds(tmp_path):
    """The quick validation table (coarse, short runs of every row) passes, and writes its JSON and table."""
    proc = tisph("validate", "--quick", "--out", tmp_path, timeout=1800)
    print(proc.stdout[-3000:], proc.stderr[-1000:])
    record = json.loads((tmp_path / "validate.json").read_text())
    assert proc.returncode == 0 and record["passed"] and record["quick"]
    names = {r["case"] for r in record["rows"]}
    assert {"couette-2d", "couette-3d-mirror", "couette-layered", "static-drop-2d", "static-drop-3d",
            "oscillating-drop-2d", "surface-diffusion-2d-k2", "surface-diffusion-3d-l2",
            "surfactant-mass-3d-shear"} <= names
    for r in record["rows"]:
        assert r["status"] == "ok" and r["error"] <= r["bound"]
    assert "| static-drop-2d |" in (tmp_path / "validate.md").read_text()


def test_row_outside_its_bound_exits_1(tmp_path, monkeypatch):
    """The same machinery with the Couette row's bound set below its measured error (2.8e-3): exit 1."""
    case = next(c for c in validate.rows(quick=True) if c.name == "couette-2d")
    tight = validate.Case(**{**case.__dict__, "bound": 1e-4})
    monkeypatch.setattr(validate, "rows", lambda quick: [tight])
    monkeypatch.chdir(ROOT)
    assert validate.validate(True, None, str(tmp_path), 1) == 1
    row = json.loads((tmp_path / "validate.json").read_text())["rows"][0]
    assert not row["passed"] and row["error"] > 1e-4
    run = next(p.parent for p in tmp_path.rglob("config.json"))  # the case's run: a `python -m tisph run` process
    command = json.loads((run / "config.json").read_text())["command"]
    assert command == shlex.join(["python", "-m", "tisph", *tight.command(run)])  # as typed, ready to run again
    assert validate.finished_run(run, tight) is not None  # --reuse takes it
    longer = validate.Case(**{**case.__dict__, "t_end": 2 * case.t_end})
    assert validate.finished_run(run, longer) is None  # not the same case


def test_unknown_case_is_refused(tmp_path):
    proc = tisph("validate", "--only", "nope", "--out", tmp_path / "v")
    assert proc.returncode == 2 and "--only nope: allowed case names couette-2d" in proc.stderr
    assert not (tmp_path / "v").exists()
