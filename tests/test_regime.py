"""Breakup regimes (tisph/regime.py): splits found on synthetic drops, and the rule on synthetic histories."""
import csv
import json
import math

import numpy as np
import pytest

from launch import run_in_process
from tisph import regime
from tisph.diagnostics import fragments

DX = 0.05


def ellipse(a=2.0, b=0.5, dx=DX):
    g = np.arange(-a - dx, a + dx, dx) + dx / 2
    x = np.stack(np.meshgrid(g, g[np.abs(g) <= b + dx], indexing="ij"), -1).reshape(-1, 2)
    return x[(x[:, 0] / a) ** 2 + (x[:, 1] / b) ** 2 < 1.0]


def splits(x_before, keep, gamma_of=None, mirror=None):
    """split_columns for a drop of which only the particles `keep` stay in place: the others are moved far
    apart, each alone (debris below the droplet size), since drop particles cannot leave the phase."""
    x = x_before.copy()
    x[~keep] = 100.0 + np.arange((~keep).sum())[:, None] * 10 * DX  # isolated single particles: debris
    vol = np.full(len(x), DX * DX)
    before = fragments(x_before, vol, 1.5 * DX, mirror=mirror) | {"x": x_before}
    now = fragments(x, vol, 1.5 * DX, mirror=mirror)
    gamma = None if gamma_of is None else gamma_of(now)
    return regime.split_columns(x, vol, now, before, 2, DX, None, gamma), now


def test_central_pinch_is_a_comparable_split_at_the_neck():
    x = ellipse()
    keep = np.abs(x[:, 0]) > 0.1
    out, now = splits(x, keep)
    assert out["n_droplets"] == 2 and out["split_comparable"] == 1
    assert out["split_tip"] == out["split_small"] == 0
    assert out["split_s"] == pytest.approx(0.0, abs=0.05)
    assert out["split_volume"] == pytest.approx(keep.sum() / 2 / len(x), rel=0.02)  # a share of the whole phase


def test_enriched_tip_droplet_is_tip_streaming_and_unenriched_is_small():
    x = ellipse()
    cut = (x[:, 0] > 1.7) & (x[:, 0] < 1.8)

    def enriched(factor):
        def gamma_of(now):
            g = np.ones(len(now["label_volume"]))
            tip = np.argsort(now["label_volume"])[-2]  # the second largest: the tip piece
            g[tip] = factor
            return g
        return gamma_of

    out, _ = splits(x, ~cut, enriched(3.0))
    assert out["split_tip"] == 1 and out["split_comparable"] == out["split_small"] == 0
    assert out["split_s"] == pytest.approx(1.75 / 2.0, abs=0.03)
    assert out["split_volume"] < regime.COMPARABLE and out["split_enrichment"] == 3.0
    plain, _ = splits(x, ~cut, enriched(1.0))
    assert plain["split_small"] == 1 and plain["split_tip"] == 0
    clean, _ = splits(x, ~cut)  # no surfactant: no tip streaming possible
    assert clean["split_small"] == 1 and math.isnan(clean["split_enrichment"])


def test_debris_is_not_a_droplet():
    """Clusters below the equivalent radius of one dx neither count as droplets nor make a split."""
    x = ellipse()
    keep = np.ones(len(x), bool)
    keep[np.argmax(x[:, 0])] = False  # one particle leaves the tip
    out, now = splits(x, keep)
    assert now["n_fragments"] == 2 and out["n_droplets"] == 1
    assert out["split_comparable"] == out["split_tip"] == out["split_small"] == 0
    assert regime.min_volume(2, DX) == pytest.approx(math.pi * DX * DX)


def test_a_piece_grown_from_debris_still_has_the_drop_as_parent():
    """A thread's beads: first below the droplet size (debris), a row later a droplet of the drop's particles
    plus the beads. The drop is its parent (not the debris it grew from), so the split is seen."""
    x = ellipse()
    vol = np.full(len(x), DX * DX)
    order = np.lexsort((x[:, 1], -x[:, 0]))  # the tip column first
    earlier = x.copy()
    earlier[order[:3], 0] += 0.2  # a 3-particle bead off the tip, below the droplet size (pi dx^2)
    before = fragments(earlier, vol, 1.5 * DX) | {"x": earlier}
    assert before["n_fragments"] == 2
    now = x.copy()
    now[order[:4], 0] += 0.2  # a fourth particle follows: a droplet, three quarters of it from the bead
    cur = fragments(now, vol, 1.5 * DX)
    out = regime.split_columns(now, vol, cur, before, 2, DX)
    assert out["n_droplets"] == 2 and out["split_small"] == 1


def test_mirror_half_box_counts_a_piece_off_the_plane_twice():
    dx = 0.1
    g = np.arange(-2.0, 2.0, dx) + dx / 2
    p = np.stack(np.meshgrid(g, g[g > 0], g, indexing="ij"), -1).reshape(-1, 3)
    # a half-ellipsoid on the plane y = 0, and far out along x a part that is off the plane
    body = p[(p[:, 0] / 1.8) ** 2 + (p[:, 1] / 0.9) ** 2 + (p[:, 2] / 0.6) ** 2 < 1.0]
    vol = np.full(len(body), dx**3)
    before = fragments(body, vol, 1.5 * dx, mirror=(1, 0.0)) | {"x": body}
    gap = (body[:, 0] > 1.2) & (body[:, 0] < 1.35)
    x = body.copy()
    x[gap] = 100.0 + np.arange(gap.sum())[:, None] * 10 * dx
    now = fragments(x, vol, 1.5 * dx, mirror=(1, 0.0))
    out = regime.split_columns(x, vol, now, before, 3, dx, None, None)
    assert out["split_small"] + out["split_comparable"] + out["split_tip"] == 1  # the tip piece touches the plane
    x[body[:, 0] > 1.35, 1] += 0.5  # lift the tip piece off the plane: it and its image are two pieces
    now = fragments(x, vol, 1.5 * dx, mirror=(1, 0.0))
    out = regime.split_columns(x, vol, now, before, 3, dx, None, None)
    assert out["split_small"] + out["split_comparable"] + out["split_tip"] == 2 and out["n_droplets"] == 3


def history(events, n_droplets, t_end=10.0, dt=0.5):
    """Rows every dt: `events` maps a time to split counts, `n_droplets` a time to the droplet count from it."""
    rows, n = [], 1
    for t in np.arange(0.0, t_end + 1e-9, dt):
        n = n_droplets.get(round(t, 6), n)
        row = {"t": float(t), "n_droplets": n, **dict.fromkeys(regime.SPLIT_KEYS, 0)}
        row.update(events.get(round(t, 6), {}))
        rows.append(row)
    return rows


@pytest.mark.parametrize("events,counts,expected", [
    ({}, {}, "steady"),
    ({4.0: {"split_comparable": 1}}, {4.0: 2}, "breakup"),
    ({4.0: {"split_small": 1}}, {4.0: 2}, "breakup"),  # an unenriched small drop pinched off: capillary
    ({4.0: {"split_tip": 2}}, {4.0: 3}, "tip_streaming"),
    ({3.0: {"split_tip": 1}, 6.0: {"split_comparable": 1}}, {3.0: 2, 6.0: 3}, "mixed"),
    ({4.0: {"split_comparable": 1}}, {4.0: 2, 4.5: 1}, "steady"),  # rejoined within PERSIST: not a split
    ({9.5: {"split_comparable": 1}}, {9.5: 2}, "steady"),  # too late to be confirmed by t_end
])
def test_classify_synthetic_histories(events, counts, expected):
    rows = history(events, counts)
    assert regime.classify(rows) == expected
    assert regime.classify(rows[:1]) == "steady"


def test_confirmed_splits_counts_and_first_time():
    rows = history({3.0: {"split_tip": 1}, 6.0: {"split_tip": 2}}, {3.0: 2, 6.0: 4})
    out = regime.confirmed_splits(rows)
    assert out == {"comparable": 0, "tip": 3, "small": 0, "first_t": 3.0}
    # the per-row regime of a prefix: tip streaming only from the row that confirms the first split
    assert [regime.classify(rows[:k + 1]) for k in (6, 7, 8)] == ["steady", "steady", "tip_streaming"]


# ---- real runs ------------------------------------------------------------------------------------------
BREAKUP = ["shear_drop", "--res", "5", "--set", "Ca=2", "--set", "Lx=12", "--t-end", "12", "--no-render",
           "--quiet"]  # a clean drop far above critical: it pinches into daughters at t ~ 9


def read_rows(out):
    with open(out / "diagnostics.csv") as f:
        return [{k: (v if k == "regime" else float(v)) for k, v in row.items()} for row in csv.DictReader(f)]


def test_real_runs_breakup_and_steady_and_resume_reproduces_the_columns(tmp_path):
    assert run_in_process(*BREAKUP, "--out", tmp_path / "whole") == 0
    summary = json.loads((tmp_path / "whole" / "summary.json").read_text())
    rows = read_rows(tmp_path / "whole")
    assert summary["regime"] == "breakup" == rows[-1]["regime"] == regime.classify(rows)
    assert summary["splits"]["comparable"] >= 1 and summary["splits"]["tip"] == 0  # clean: no tip streaming
    assert 6.0 < summary["splits"]["first_t"] < 11.0 and summary["n_droplets"] >= 2
    assert rows[0]["regime"] == "steady" and {r["regime"] for r in rows} == {"steady", "breakup"}
    # stopped between rows after the first split and resumed: the split columns come out byte for byte
    first = next(r for r in rows if r["split_comparable"] + r["split_small"] > 0)
    assert run_in_process(*BREAKUP, "--out", tmp_path / "split", "--max-steps", int(first["step"]) + 3,
                   "--checkpoint-every", 100000) == 0  # a checkpoint at the stop only
    assert run_in_process("--resume", tmp_path / "split", "--quiet") == 0
    whole, split = (tmp_path / name / "diagnostics.csv" for name in ("whole", "split"))
    assert whole.read_bytes() == split.read_bytes()
    # below critical: steady
    steady = ["shear_drop", "--res", "5", "--t-end", "3", "--no-render", "--quiet", "--out", tmp_path / "s"]
    assert run_in_process(*steady) == 0
    assert json.loads((tmp_path / "s" / "summary.json").read_text())["regime"] == "steady"
