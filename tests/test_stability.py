"""A sample of the stability matrix (benchmarks/stability.py --quick) through the sweep engine."""
import json
import sys

import pytest

from launch import ROOT
from pictures import not_blank


@pytest.mark.slow
def test_stress_matrix_sample(tmp_path):
    """benchmarks/stability.py --quick: sweeps/stability-quick.toml through the sweep engine (one case stable,
    one the density check stops, one with surfactant), each case's folder read back into stability.json/.png."""
    sys.path.insert(0, str(ROOT / "benchmarks"))
    import stability

    committed = (stability.RESULTS / "stability.json").read_bytes()
    assert stability.main(["--quick", "--out", str(tmp_path)]) == 0
    assert (stability.RESULTS / "stability.json").read_bytes() == committed  # a quick run writes under --out
    assert not_blank(tmp_path / "stability.png")
    record = json.loads((tmp_path / "stability.json").read_text())  # written with allow_nan=False: no NaN
    results = record["cases"]
    assert record["specs"]["stability-quick"]["cases"] == len(results) == 3
    for res in results:
        assert res["outcome"] in ("stable", "failed"), res
        assert (res["exit_code"] == 0) == (res["outcome"] == "stable") and res["exit_code"] in (0, 3)
        assert (tmp_path / "stability-quick" / "cases" / res["case"] / "summary.json").is_file()
        if res["outcome"] == "failed":  # the 1 % bound, exceeded within a few steps
            assert res["cause"] == "density check" and 0.0 < res["t_stop"] < res["t_end"], res
            assert "density check" in res["failure"] and res["density_error_max"] is not None
        else:  # the volumes the densities imply: small, and not zero by construction
            assert res["t_reached"] >= res["t_end"] - 1e-9
            assert 0.0 < res["fluid_volume_rel_error"] < 0.03
            assert 0.0 < res["drop_volume_rel_drift"] < 0.05
            assert res["momentum_x_rel"] < 1e-8  # the symmetric shear cell: zero net x momentum
    assert {r["outcome"] for r in results} == {"stable", "failed"}
    surfactant = [r for r in results if r.get("surfactant_rel_drift") is not None]
    assert len(surfactant) == 1 and abs(surfactant[0]["surfactant_rel_drift"]) < 1e-10
