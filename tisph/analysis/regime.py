"""Breakup regime of a drop in shear from its fragment history (paper Figs. 4-8): steady, breakup,
tip_streaming or mixed, each of the last three also as ``*_unconfirmed``, and shedding_unresolved. The rule,
its thresholds and why: docs/paper.md, "Breakup regimes"; docs/equations.md, BR.

Per output row (``split_columns``), from the drop particles of this snapshot and of the previous row's
(snapshots are in particle-id order, so an index is the same particle in both):
- droplets: fragments (``diagnostics.fragments``, link 1.5 dx) whose equivalent radius is at least
  MIN_RADIUS particle spacings; smaller clusters are lattice debris, not resolved droplets. A droplet's name is
  the index of its first particle; debris particles count with their nearest droplet where an owner is needed;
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
  - comparable: v >= COMPARABLE, or any piece of a parent that fell apart (its remainder keeps less than
    SIBLING of the parent's volume: a thread breaking into beads, each of which may be under COMPARABLE);
  - tip: v < COMPARABLE, s >= TIP and g >= ENRICHED (surfactant-laden droplets off the tips);
  - small: any other small piece (satellites of a pinch-off, unenriched drops off a tip).
Columns: n_droplets; split_comparable, split_tip, split_small (new fragments at this row, counted in the full
system: in a half box a piece off the mirror plane is two); split_s, split_volume, split_enrichment of this
row's smallest new fragment (NaN without a split); split_pieces, this row's new fragments as
"KIND:PIECE:REMAINDER:COUNT" words (droplet names); lineage, where each droplet of the previous row went, as
"PREVIOUS>NOW" words (the droplet now holding most of its particles); shed_floor (with surfactant, else NaN),
the least surfactant_shed that counts as shed: ENRICHED interface elements' worth, ENRICHED dx^(d-1) / A_0
with A_0 the interface of the drop at rest (2 pi R, 4 pi R^2), i.e. what one lattice spacing of interface holds
at the tips' enrichment (2.4 % at R/dx = 10 in 2D, 0.75 % at R/dx = 4 in 3D).

``classify(rows)``: a split is confirmed once it has persisted for PERSIST (one strain unit 1/G): its piece
and its remainder, followed row by row through ``lineage``, are in different droplets at every row up to
PERSIST after it (rows without ``split_pieces``, written before it existed: the droplet count stayed above its
value before the split). A split still apart at the last row but younger than PERSIST (the run ended, or
failed, in its last strain unit) is unconfirmed. The regime of the confirmed splits: tip_streaming a tip split
and no other; breakup comparable or small splits and no tip split; mixed both; steady none. Where the
unconfirmed splits would change it, ``REGIME_unconfirmed`` of the regime with them. A steady drop whose
surfactant_shed (the surfactant carried by clusters off the largest fragment) stayed at or above shed_floor at
every row for PERSIST is shedding_unresolved: tip streaming into clusters below the droplet size.
"""
from __future__ import annotations

import math

import numpy as np

from tisph.analysis import diagnostics

REGIMES = ("steady", "breakup", "tip_streaming", "mixed")
UNCONFIRMED = "_unconfirmed"  # suffix: the regime the last rows' splits would give, not confirmed yet
SHEDDING = "shedding_unresolved"
OUTCOMES = (*REGIMES, *(r + UNCONFIRMED for r in REGIMES[1:]), SHEDDING)  # every value classify() returns
MIN_RADIUS = 1.0  # [dx] equivalent radius of the smallest droplet
COMPARABLE = 0.1  # volume share of the drop phase from which a fragment is a daughter drop
SIBLING = 0.5  # share of its parent below which the remainder of a split is no drop the others left
TIP = 0.75  # s from which a split is at a tip (the outer quarter of the half-length)
ENRICHED = 1.5  # surfactant enrichment g from which a small fragment carries the tips' surfactant
PERSIST = 1.0  # [1/G] how long a split (or unresolved shedding) must last
KINDS = ("comparable", "tip", "small")
SPLIT_KEYS = ("split_comparable", "split_tip", "split_small")


def min_volume(dim: int, dx: float) -> float:
    """Volume of a droplet of equivalent radius MIN_RADIUS dx (area in 2D)."""
    r = MIN_RADIUS * dx
    return math.pi * r * r if dim == 2 else 4.0 / 3.0 * math.pi * r**3


def shed_floor(dim: int, dx: float, volume: float) -> float:
    """The least surfactant share that counts as shed (module docstring): ENRICHED dx^(d-1) over the interface
    of a drop of this volume at rest."""
    if dim == 2:
        area = 2.0 * math.pi * math.sqrt(volume / math.pi)
    else:
        area = 4.0 * math.pi * (3.0 * volume / (4.0 * math.pi)) ** (2.0 / 3.0)
    return ENRICHED * dx ** (dim - 1) / area


def enrichment(carrier_label, mass, area, n_labels: int) -> np.ndarray:
    """g of each fragment label: the mean Gamma of its carriers (sum m_s / sum A) over the mean Gamma of the
    whole interface (NaN for a label without carrier area)."""
    m = np.bincount(carrier_label, weights=mass, minlength=n_labels)
    a = np.bincount(carrier_label, weights=area, minlength=n_labels)
    whole = np.sum(mass) / np.sum(area)
    return np.divide(m, a * whole, out=np.full(n_labels, np.nan), where=a > 0)


def _owners(frag: dict, x, dim: int, dx: float, period_x) -> np.ndarray | None:
    """The droplet label of each drop particle: debris particles (clusters below the droplet size, e.g. a
    thread's beads before they are droplets) count with the nearest droplet, so a piece that grows out of
    debris still has its drop as parent. None when there is no droplet."""
    labels = frag["labels"]
    droplet = frag["label_volume"] >= min_volume(dim, dx)
    if not droplet.any():
        return None
    own = droplet[labels]
    if own.all():
        return labels
    out = labels.copy()
    out[~own] = labels[own][diagnostics.nearest(x[own], x[~own], period_x)]
    return out


def _names(labels, n_labels: int) -> np.ndarray:
    """The name of each label: the index of its first particle (the same droplet has the same name in the row
    that finds it and, as the previous row, in the next)."""
    first = np.full(n_labels, len(labels))
    np.minimum.at(first, labels, np.arange(len(labels)))
    return first


def _majority(a, b) -> tuple:
    """For each value of a: the value of b most of its particles have (ties: the lowest); (a values, b values)."""
    if len(a) == 0:
        return np.zeros(0, int), np.zeros(0, int)
    pairs, counts = np.unique(np.c_[a, b], axis=0, return_counts=True)
    pairs = pairs[np.lexsort((pairs[:, 1], -counts, pairs[:, 0]))]
    return pairs[np.r_[True, pairs[1:, 0] != pairs[:-1, 0]]].T


def split_columns(x, vol, current: dict, previous: dict | None, dim: int, dx: float, period_x=None,
                  gamma=None) -> dict:
    """The droplet count, this row's splits and the droplets' lineage (module docstring). ``current``:
    fragments() of the drop particles x, vol at this row; ``previous``: the same at the previous row plus its
    positions "x" (None at the first row); ``gamma``: the enrichment of each current label (None for a clean
    drop)."""
    labels, volume, mult = current["labels"], current["label_volume"], current["multiplicity"]
    total = float(np.sum(volume * mult))
    droplet = volume >= min_volume(dim, dx)
    out = {"n_droplets": int(np.sum(mult[droplet])), **{k: 0 for k in SPLIT_KEYS},
           "split_s": math.nan, "split_volume": math.nan, "split_enrichment": math.nan, "split_pieces": "",
           "lineage": "", "shed_floor": shed_floor(dim, dx, total) if gamma is not None else math.nan}
    if previous is None:
        return out
    parents = _owners(previous, previous["x"], dim, dx, period_x)
    owners = _owners(current, x, dim, dx, period_x)
    if parents is None or owners is None:
        return out
    name_now, name_before = _names(labels, len(volume)), _names(previous["labels"], len(previous["label_volume"]))
    # where each droplet of the previous row went: the droplet now holding most of its particles
    before = previous["label_volume"] >= min_volume(dim, dx)
    held = before[previous["labels"]]
    went_from, went_to = _majority(previous["labels"][held], owners[held])
    out["lineage"] = " ".join(f"{name_before[p]}>{name_now[c]}" for p, c in zip(went_from, went_to))
    # the parent of each current droplet: the previous droplet holding most of its particles
    mine = droplet[labels]
    child, parent = _majority(labels[mine], parents[mine])
    smallest, words = math.inf, []
    for par in np.unique(parent):
        pieces = child[parent == par]
        if len(pieces) < 2 or previous["label_volume"][par] / total < COMPARABLE:
            continue
        pieces = pieces[np.argsort(-volume[pieces], kind="stable")]
        fell_apart = volume[pieces[0]] < SIBLING * previous["label_volume"][par]
        members = np.isin(labels, pieces)
        for piece in pieces[1:]:
            v = float(volume[piece] / total)
            s = diagnostics.split_position(x[members], vol[members], labels[members] == piece, period_x)
            g = float(gamma[piece]) if gamma is not None else math.nan
            kind = ("comparable" if v >= COMPARABLE or fell_apart
                    else "tip" if s >= TIP and g >= ENRICHED else "small")
            out[f"split_{kind}"] += int(mult[piece])
            words.append(f"{kind}:{name_now[piece]}:{name_now[pieces[0]]}:{int(mult[piece])}")
            if v < smallest:
                smallest = v
                out.update(split_s=s, split_volume=v, split_enrichment=g)
    out["split_pieces"] = " ".join(words)
    return out


def _number(value) -> float:
    """A row value as a float (rows read back from diagnostics.csv hold text; empty is NaN)."""
    try:
        return float(value)
    except (TypeError, ValueError):
        return math.nan


def _count(value) -> int:
    number = _number(value)
    return int(number) if math.isfinite(number) else 0


def _pieces(row: dict) -> list | None:
    """The row's new fragments as (kind, piece, remainder, count); None for a row without split_pieces."""
    text = row.get("split_pieces")
    if text is None:
        return None
    out = []
    for word in str(text).split():
        kind, piece, rest, count = word.split(":")
        out.append((kind, int(piece), int(rest), int(count)))
    return out


def _lineage(row: dict) -> dict:
    pairs = (word.split(">") for word in str(row.get("lineage") or "").split())
    return {int(a): int(b) for a, b in pairs}


def split_states(rows: list) -> list:
    """Every split of these rows as (t, kind, count, state), state 'confirmed', 'unconfirmed' (apart at the last
    row, younger than PERSIST) or 'rejoined' (module docstring)."""
    t = np.array([_number(r["t"]) for r in rows], dtype=float)
    lineage = [None] * len(rows)
    out = []
    for i in range(1, len(rows)):
        end = t[i] + PERSIST - 1e-9
        pieces = _pieces(rows[i])
        if pieces is None:  # an older row: splits counted by kind, followed by the droplet count
            new = {kind: _count(rows[i].get(f"split_{kind}")) for kind in KINDS}
            if not any(new.values()):
                continue
            n = np.array([_number(r.get("n_droplets", 1)) for r in rows[i:]])
            apart = n > _number(rows[i - 1].get("n_droplets", 1))
            later = np.flatnonzero(t[i:] >= end)
            state = ("rejoined" if not apart[:later[0] + 1].all() else "confirmed") if len(later) else (
                "unconfirmed" if apart.all() else "rejoined")
            out += [(float(t[i]), kind, count, state) for kind, count in new.items() if count]
            continue
        for kind, piece, rest, count in pieces:
            state = "unconfirmed"
            for k in range(i + 1, len(rows)):
                if lineage[k] is None:
                    lineage[k] = _lineage(rows[k])
                piece, rest = lineage[k].get(piece), lineage[k].get(rest)
                if piece is None or rest is None or piece == rest:
                    state = "rejoined"
                    break
                if t[k] >= end:
                    state = "confirmed"
                    break
            out.append((float(t[i]), kind, count, state))
    return out


def confirmed_splits(rows: list) -> dict:
    """Counts of the confirmed splits of each kind (module docstring) in these rows, the time of the first
    (None if none), and under 'unconfirmed' the counts of those not confirmed yet."""
    out = {**dict.fromkeys(KINDS, 0), "first_t": None, "unconfirmed": dict.fromkeys(KINDS, 0)}
    for t, kind, count, state in split_states(rows):
        if state == "confirmed":
            out[kind] += count
            out["first_t"] = t if out["first_t"] is None else out["first_t"]
        elif state == "unconfirmed":
            out["unconfirmed"][kind] += count
    return out


def shedding(rows: list) -> bool:
    """Whether surfactant_shed stayed at or above shed_floor at every row for PERSIST (module docstring)."""
    start = None
    for row in rows:
        t, shed, floor = (_number(row.get(k)) for k in ("t", "surfactant_shed", "shed_floor"))
        if not shed >= floor:  # also NaN: no surfactant, or a row without the columns
            start = None
            continue
        start = t if start is None else start
        if t - start >= PERSIST - 1e-9:
            return True
    return False


def _regime(tip: bool, other: bool) -> str:
    return "mixed" if tip and other else "tip_streaming" if tip else "breakup" if other else "steady"


def classify(rows: list) -> str:
    """The regime of these rows (one of OUTCOMES; the module docstring's rule)."""
    splits = confirmed_splits(rows)
    pending = splits["unconfirmed"]
    tip, other = splits["tip"] > 0, splits["comparable"] + splits["small"] > 0
    regime = _regime(tip, other)
    later = _regime(tip or pending["tip"] > 0, other or pending["comparable"] + pending["small"] > 0)
    if later != regime:
        return later + UNCONFIRMED
    if regime == "steady" and shedding(rows):
        return SHEDDING
    return regime
