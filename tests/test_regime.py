"""Breakup regimes (tisph/analysis/regime.py): splits found on synthetic drops, and the rule on synthetic histories."""
import csv
import json
import math

import numpy as np
import pytest

from launch import run_in_process
from tisph.analysis import regime
from tisph.analysis.diagnostics import fragments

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
    ({9.5: {"split_comparable": 1}}, {9.5: 2}, "breakup_unconfirmed"),  # too late to be confirmed by t_end
    ({9.5: {"split_comparable": 1}}, {9.5: 2, 10.0: 1}, "steady"),  # and rejoined at the last row
    ({3.0: {"split_tip": 1}, 9.5: {"split_small": 1}}, {3.0: 2, 9.5: 3}, "mixed_unconfirmed"),
    ({3.0: {"split_comparable": 1}, 9.5: {"split_small": 1}}, {3.0: 2, 9.5: 3}, "breakup"),  # the same regime
])
def test_classify_synthetic_histories(events, counts, expected):
    rows = history(events, counts)
    assert regime.classify(rows) == expected
    assert regime.classify(rows[:1]) == "steady"


def test_confirmed_splits_counts_and_first_time():
    rows = history({3.0: {"split_tip": 1}, 6.0: {"split_tip": 2}}, {3.0: 2, 6.0: 4})
    out = regime.confirmed_splits(rows)
    assert out == {"comparable": 0, "tip": 3, "small": 0, "first_t": 3.0, "unconfirmed": dict.fromkeys(regime.KINDS, 0)}
    # the per-row regime of a prefix: unconfirmed from the split's row, tip streaming from the row that confirms it
    assert [regime.classify(rows[:k + 1]) for k in (5, 6, 7, 8)] == [
        "steady", "tip_streaming_unconfirmed", "tip_streaming_unconfirmed", "tip_streaming"]
    assert regime.confirmed_splits(rows[:8])["unconfirmed"] == {"comparable": 0, "tip": 1, "small": 0}


# ---- the rule's edge cases: shedding below the droplet size, a thread's beads, the last strain unit, a split
# that rejoins while another forms; synthetic histories, and films of synthetic drops in a periodic-x box ----
def film(frames, period=None, gamma_of=None, dx=DX):
    """diagnostics rows of a sequence of (t, positions) of the same drop particles, the split columns computed
    as drop_columns computes them (fragments of this and the previous frame, minimum image in x with period)."""
    rows, before = [], None
    for t, x in frames:
        vol = np.full(len(x), dx * dx)
        now = fragments(x, vol, 1.5 * dx, period_x=period)
        gamma = None if gamma_of is None else gamma_of(x, now)
        rows.append({"t": t, **regime.split_columns(x, vol, now, before, 2, dx, period, gamma)})
        before = now | {"x": x}
    return rows


def cut(x, slices, half=0.06):
    """x with the particles within `half` of each x position in `slices` moved far off in z, each alone
    (debris below the droplet size: drop particles cannot leave the phase)."""
    out = x.copy()
    gone = np.zeros(len(x), bool)
    for c in slices:
        gone |= np.abs(x[:, 0] - c) < half
    out[gone, 1] = 100.0 + np.arange(gone.sum()) * 10 * DX
    return out


def seam(x, period):
    """The drop moved onto the periodic seam: its centre at x = +-period/2, positions wrapped into the box."""
    out = x.copy()
    out[:, 0] = np.mod(x[:, 0] + period, period) - period / 2
    return out


PERIOD = 12.0


@pytest.mark.parametrize("period", [None, PERIOD], ids=["open", "periodic-seam"])
def test_a_thread_breaking_into_beads_is_breakup(period):
    """A long thread breaks into 16 beads, each under 10 % of the volume, the end beads surfactant-laden
    (g = 3): capillary breakup of the thread, not tip streaming. Before the parent-fell-apart rule the end beads
    counted as tip splits and the middle ones as small: mixed."""
    thread = ellipse(a=4.0, b=0.25)
    positions = np.linspace(-4.0, 4.0, 17)[1:-1]
    beads = cut(thread, positions)
    if period:
        thread, beads = seam(thread, period), seam(beads, period)
    ends = np.abs(ellipse(a=4.0, b=0.25)[:, 0]) > positions[-2]  # the outermost bead at each end

    def gamma_of(x, now):
        return np.where(np.bincount(now["labels"], weights=ends, minlength=len(now["label_volume"])) > 0, 3.0, 1.0)

    rows = film([(0.0, thread)] + [(t, beads) for t in (0.5, 1.0, 1.5, 2.0)], period, gamma_of)
    split = rows[1]
    shares = np.sort(fragments(beads, np.full(len(beads), DX * DX), 1.5 * DX, period_x=period)["volumes"])[::-1]
    assert split["n_droplets"] == 16 and shares[0] / shares.sum() < regime.COMPARABLE  # every bead under 10 %
    assert split["split_comparable"] == 15 and split["split_tip"] == split["split_small"] == 0
    assert regime.classify(rows) == "breakup" and regime.classify(rows[:2]) == "breakup_unconfirmed"
    # a drop that keeps most of itself is still judged piece by piece: the enriched tip droplet is a tip split
    drop = ellipse()
    tip = cut(drop, [1.75], half=0.05)
    if period:
        drop, tip = seam(drop, period), seam(tip, period)
    outer = ellipse()[:, 0] > 1.8  # the tip piece's particles
    rows = film([(0.0, drop)] + [(t, tip) for t in (0.5, 1.0, 1.5)], period, lambda x, now: np.where(
        np.bincount(now["labels"], weights=outer, minlength=len(now["label_volume"])) > 0, 3.0, 1.0))
    assert rows[1]["split_tip"] == 1 and regime.classify(rows) == "tip_streaming"


@pytest.mark.parametrize("period", [None, PERIOD], ids=["open", "periodic-seam"])
def test_a_split_that_rejoins_while_another_forms_is_not_confirmed(period):
    """A piece pinches off at one end (t = 0.5), rejoins while one pinches off at the other (t = 1), which
    rejoins at t = 2: the droplet count stays 2 for a strain unit, but neither split lasted one. The count
    rule confirmed the first; following each split through the lineage does not."""
    drop = ellipse()
    left, right = cut(drop, [-1.0]), cut(drop, [1.0])
    frames = [(0.0, drop), (0.5, left), (1.0, right), (1.5, right)] + [(t, drop) for t in (2.0, 2.5, 3.0, 3.5)]
    if period:
        frames = [(t, seam(x, period)) for t, x in frames]
    rows = film(frames, period)
    assert [r["n_droplets"] for r in rows[:5]] == [1, 2, 2, 2, 1]
    assert rows[1]["split_comparable"] == rows[2]["split_comparable"] == 1
    a, b = (r["split_pieces"].split(":")[1] for r in rows[1:3])
    assert a != b and f"{a}>" in rows[2]["lineage"]  # the first piece went back into the drop at t = 1
    assert regime.classify(rows) == "steady" and regime.confirmed_splits(rows)["comparable"] == 0
    legacy = [{k: v for k, v in r.items() if k not in ("split_pieces", "lineage")} for r in rows]
    assert regime.classify(legacy) == "breakup"  # what the droplet count alone said
    # the same second split, kept: confirmed a strain unit after it, while the first still is not
    kept = film(frames[:4] + [(t, frames[3][1]) for t in (2.0, 2.5)], period)
    assert regime.classify(kept) == "breakup" and regime.confirmed_splits(kept)["first_t"] == 1.0


@pytest.mark.parametrize("period", [None, PERIOD], ids=["open", "periodic-seam"])
def test_a_split_in_the_last_strain_unit_is_reported_unconfirmed(period):
    """A drop that pinches in two at t = 9.5 of 10: before, steady (never confirmed); now breakup_unconfirmed,
    with the split counted under 'unconfirmed'; one that rejoins at the last row is steady."""
    drop, pinched = ellipse(), cut(ellipse(), [0.0])
    if period:
        drop, pinched = seam(drop, period), seam(pinched, period)
    rows = film([(t, drop) for t in np.arange(0.0, 9.5, 0.5)] + [(9.5, pinched), (10.0, pinched)], period)
    assert regime.classify(rows) == "breakup_unconfirmed"
    splits = regime.confirmed_splits(rows)
    assert splits["comparable"] == 0 and splits["unconfirmed"] == {"comparable": 1, "tip": 0, "small": 0}
    assert regime.classify(film([(t, drop) for t in np.arange(0.0, 9.5, 0.5)] + [(9.5, pinched), (10.0, drop)],
                                period)) == "steady"


SHED = 1.5 * 0.1 / (2 * math.pi)  # shed_floor in 2D at R/dx = 10: ENRICHED dx / (2 pi R)


def shed_history(shed: dict, t_end=10.0, dt=0.3, n_droplets=None):
    rows = history({}, n_droplets or {}, t_end, dt)
    value = 0.0
    for row in rows:
        value = shed.get(round(row["t"], 6), value)
        row.update(surfactant_shed=value, shed_floor=SHED)
    return rows


@pytest.mark.parametrize("shed,expected", [
    ({}, "steady"),
    ({3.6: 0.073}, "shedding_unresolved"),  # fig8-2d-res10, Pe_s 100, beta 0.5: 7.3 % from t = 3.6 to the end
    ({3.6: 0.073, 4.2: 0.0}, "steady"),  # shed for less than a strain unit: flicker
    ({3.6: 0.5 * SHED}, "steady"),  # below one interface element's worth at the tips' enrichment
])
def test_surfactant_shed_below_the_droplet_size_is_shedding_unresolved(shed, expected):
    """Clusters below the droplet size carrying 7 % of the surfactant off the drop: shedding_unresolved, not
    steady; the floor is ENRICHED dx^(d-1) over the rest interface."""
    assert regime.shed_floor(2, 0.1, math.pi) == pytest.approx(SHED) and 0.02 < SHED < 0.025
    assert regime.shed_floor(3, 0.25, 4 / 3 * math.pi) == pytest.approx(1.5 * 0.25**2 / (4 * math.pi))
    rows = shed_history(shed)
    assert regime.classify(rows) == expected
    text = [{k: str(v) for k, v in r.items()} for r in rows]  # as read back from diagnostics.csv
    assert regime.classify(text) == expected


def test_a_confirmed_split_takes_precedence_over_shedding_and_columns_carry_the_floor():
    rows = shed_history({3.6: 0.073}, n_droplets={6.0: 2})
    rows[int(round(6.0 / 0.3))]["split_comparable"] = 1
    assert regime.classify(rows) == "breakup"
    x = ellipse()
    vol = np.full(len(x), DX * DX)
    now = fragments(x, vol, 1.5 * DX)
    clean = regime.split_columns(x, vol, now, None, 2, DX)
    laden = regime.split_columns(x, vol, now, None, 2, DX, None, np.ones(len(now["label_volume"])))
    assert math.isnan(clean["shed_floor"])
    assert laden["shed_floor"] == pytest.approx(regime.shed_floor(2, DX, len(x) * DX * DX))
    assert set(clean) == set(laden) and {"split_pieces", "lineage"} <= set(clean)  # the same columns every row


# ---- real runs ------------------------------------------------------------------------------------------
BREAKUP = ["shear_drop", "--res", "5", "--set", "Ca=2", "--set", "Lx=12", "--t-end", "12", "--no-render",
           "--quiet"]  # a clean drop far above critical: it pinches into daughters at t ~ 9


def read_rows(out):
    with open(out / "diagnostics.csv") as f:
        return [{k: (v if k in ("regime", "split_pieces", "lineage") else float(v)) for k, v in row.items()}
                for row in csv.DictReader(f)]


@pytest.mark.slow
def test_real_runs_breakup_and_steady_and_resume_reproduces_the_columns(tmp_path):
    assert run_in_process(*BREAKUP, "--out", tmp_path / "whole") == 0
    summary = json.loads((tmp_path / "whole" / "summary.json").read_text())
    rows = read_rows(tmp_path / "whole")
    assert summary["regime"] == "breakup" == rows[-1]["regime"] == regime.classify(rows)
    assert summary["splits"]["comparable"] >= 1 and summary["splits"]["tip"] == 0  # clean: no tip streaming
    assert 6.0 < summary["splits"]["first_t"] < 11.0 and summary["n_droplets"] >= 2
    assert rows[0]["regime"] == "steady" and {r["regime"] for r in rows} == {"steady", "breakup_unconfirmed",
                                                                           "breakup"}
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
