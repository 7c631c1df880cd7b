"""Breakup regime of a drop in shear from its fragment history (paper Figs. 4-8): steady, breakup,
tip_streaming or mixed. The rule, its thresholds and why: README, "Breakup regimes"; docs/equations.md, BR.

Per output row (``split_columns``), from the drop particles of this snapshot and of the previous row's
(snapshots are in particle-id order, so an index is the same particle in both):
- droplets: fragments (``diagnostics.fragments``, link 1.5 dx) whose equivalent radius is at least
  MIN_RADIUS particle spacings; smaller clusters are lattice debris, not resolved droplets;
- a split: a droplet of the previous row (the parent) whose particles now form two or more droplets. The
  largest piece is the remainder; each other piece is a new fragment, with
  - v, its volume share of the whole drop phase;
  - where it left the parent, s = |(p - c) . e| / L: p the midpoint of its closest pair with the other
    pieces, c, e and L the centroid, major axis (shear plane) and half-length along it of the parent's
    particles now: s near 0 is the neck of a drop pinching in the middle, s near 1 a tip;
  - g, its surfactant enrichment: the mean Gamma of its carriers (sum m_s / sum A) over that of the whole
    interface. A uniformly covered small droplet has g = 1 although its share of the surfactant exceeds its
    volume share by about R / r, so the share ratio is no signature of tip streaming; g is.
- each new fragment of a parent with v >= COMPARABLE (the drop or a daughter, not shed debris breaking up
  further) is one of
  - comparable: v >= COMPARABLE;
  - tip: v < COMPARABLE, s >= TIP and g >= ENRICHED (surfactant-laden droplets off the tips);
  - small: any other small piece (satellites of a pinch-off, unenriched drops off a tip).
Columns: n_droplets; split_comparable, split_tip, split_small (new fragments at this row, counted in the full
system: in a half box a piece off the mirror plane is two); split_s, split_volume, split_enrichment of this
row's smallest new fragment (NaN without a split).

``classify(rows)``: a split counts once it has persisted, i.e. the droplet count stayed above its value before
the split at every row up to PERSIST (one strain unit 1/G) after it; a later split pending confirmation is
not counted yet. tip_streaming: a tip split and no other; breakup: comparable or small splits and no tip
split; mixed: both; steady: no split.
"""
from __future__ import annotations

import math

import numpy as np

from . import diagnostics

REGIMES = ("steady", "breakup", "tip_streaming", "mixed")
MIN_RADIUS = 1.0  # [dx] equivalent radius of the smallest droplet
COMPARABLE = 0.1  # volume share of the drop phase from which a fragment is a daughter drop
TIP = 0.75  # s from which a split is at a tip (the outer quarter of the half-length)
ENRICHED = 1.5  # surfactant enrichment g from which a small fragment carries the tips' surfactant
PERSIST = 1.0  # [1/G] how long a split must last
KINDS = ("comparable", "tip", "small")
SPLIT_KEYS = ("split_comparable", "split_tip", "split_small")


def min_volume(dim: int, dx: float) -> float:
    """Volume of a droplet of equivalent radius MIN_RADIUS dx (area in 2D)."""
    r = MIN_RADIUS * dx
    return math.pi * r * r if dim == 2 else 4.0 / 3.0 * math.pi * r**3


def enrichment(carrier_label, mass, area, n_labels: int) -> np.ndarray:
    """g of each fragment label: the mean Gamma of its carriers (sum m_s / sum A) over the mean Gamma of the
    whole interface (NaN for a label without carrier area)."""
    m = np.bincount(carrier_label, weights=mass, minlength=n_labels)
    a = np.bincount(carrier_label, weights=area, minlength=n_labels)
    whole = np.sum(mass) / np.sum(area)
    return np.divide(m, a * whole, out=np.full(n_labels, np.nan), where=a > 0)


def _parents(previous: dict, dim: int, dx: float, period_x) -> np.ndarray | None:
    """The previous row's droplet label of each drop particle: debris particles (clusters below the droplet
    size, e.g. a thread's beads before they are droplets) count with the nearest droplet, so a piece that
    grows out of debris still has its drop as parent. None when the previous row had no droplet."""
    labels, x = previous["labels"], previous["x"]
    droplet = previous["label_volume"] >= min_volume(dim, dx)
    if not droplet.any():
        return None
    own = droplet[labels]
    if own.all():
        return labels
    out = labels.copy()
    out[~own] = labels[own][diagnostics.nearest(x[own], x[~own], period_x)]
    return out


def split_columns(x, vol, current: dict, previous: dict | None, dim: int, dx: float, period_x=None,
                  gamma=None) -> dict:
    """The droplet count and this row's splits (module docstring). ``current``: fragments() of the drop
    particles x, vol at this row; ``previous``: the same at the previous row plus its positions "x" (None at
    the first row); ``gamma``: the enrichment of each current label (None for a clean drop)."""
    labels, volume, mult = current["labels"], current["label_volume"], current["multiplicity"]
    total = float(np.sum(volume * mult))
    droplet = volume >= min_volume(dim, dx)
    out = {"n_droplets": int(np.sum(mult[droplet])), **{k: 0 for k in SPLIT_KEYS},
           "split_s": math.nan, "split_volume": math.nan, "split_enrichment": math.nan}
    parents = None if previous is None else _parents(previous, dim, dx, period_x)
    if parents is None:
        return out
    # the parent of each current droplet: the previous droplet holding most of its particles
    pairs, counts = np.unique(np.c_[labels, parents], axis=0, return_counts=True)
    keep = droplet[pairs[:, 0]]
    pairs, counts = pairs[keep], counts[keep]
    pairs = pairs[np.lexsort((-counts, pairs[:, 0]))]
    child, parent = pairs[np.r_[True, pairs[1:, 0] != pairs[:-1, 0]]].T
    smallest = math.inf
    for par in np.unique(parent):
        pieces = child[parent == par]
        if len(pieces) < 2 or previous["label_volume"][par] / total < COMPARABLE:
            continue
        pieces = pieces[np.argsort(-volume[pieces], kind="stable")]
        members = np.isin(labels, pieces)
        for piece in pieces[1:]:
            v = float(volume[piece] / total)
            s = diagnostics.split_position(x[members], vol[members], labels[members] == piece, period_x)
            g = float(gamma[piece]) if gamma is not None else math.nan
            kind = "comparable" if v >= COMPARABLE else "tip" if s >= TIP and g >= ENRICHED else "small"
            out[f"split_{kind}"] += int(mult[piece])
            if v < smallest:
                smallest = v
                out.update(split_s=s, split_volume=v, split_enrichment=g)
    return out


def confirmed_splits(rows: list) -> dict:
    """Counts of the persistent splits of each kind (module docstring) in these rows, and the time of the
    first (None if none)."""
    t = np.array([r["t"] for r in rows], dtype=float)
    n = np.array([r.get("n_droplets", 1) for r in rows])
    out = {**dict.fromkeys(KINDS, 0), "first_t": None}
    for i in range(1, len(rows)):
        new = {kind: rows[i].get(f"split_{kind}", 0) for kind in KINDS}
        if not any(new.values()):
            continue
        later = np.flatnonzero(t >= t[i] + PERSIST - 1e-9)
        if not len(later):
            continue  # not confirmed yet
        window = slice(i, later[0] + 1)
        if np.all(n[window] > n[i - 1]):
            for kind, count in new.items():
                out[kind] += count
            out["first_t"] = out["first_t"] if out["first_t"] is not None else float(t[i])
    return out


def classify(rows: list) -> str:
    """The regime of these rows (the module docstring's rule)."""
    splits = confirmed_splits(rows)
    tip, other = splits["tip"] > 0, splits["comparable"] + splits["small"] > 0
    return "mixed" if tip and other else "tip_streaming" if tip else "breakup" if other else "steady"
