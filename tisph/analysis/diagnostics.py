"""Drop diagnostics on snapshot arrays (pure numpy, no Taichi), used at output intervals.

Axis convention: positions ``x`` have shape (N, d); d = 2 (columns x, z) or d = 3 (columns x, y, z).
Axis 0 (x, the flow direction) may be periodic with length ``period_x``; the shear plane x-z is the
pair of axes (0, d-1). All "drop" arrays hold the drop-phase particles only (select them before calling).

What is measured (Adami, Hu & Adams, drops in simple shear, Figs. 2-3): the Taylor deformation
D = (a - b)/(a + b) with a, b the major/minor semi-axes of the drop section in the shear plane, and the
inclination angle of the major axis to the flow (x) direction.

- ``drop_centroid``        weighted centroid with the periodic wrap in x handled, and unwrapped positions.
- ``deformation``          D, angle, a, b from the second-moment (gyration) tensor of the drop volume.
- ``interface_deformation`` D from max/min centroid distance of interface particles (cross-check).
- ``fragments``            connected components (break-up detection): scipy KD-tree pairs, graph components.
- ``split_position``       where a piece left its parent drop (0 the middle, 1 a tip).
- ``carrier_labels``       the fragment each surfactant carrier belongs to.
- ``signed_elongation``    I_xx - I_zz of the shear-plane gyration tensor (oscillation signal).
- ``oscillation_frequency``, ``decay_rate``  analysis of such a time signal.
"""
from __future__ import annotations

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

__all__ = ["drop_centroid", "gyration_xz", "deformation", "interface_deformation", "fragments",
           "carrier_labels", "nearest", "split_position",
           "signed_elongation", "oscillation_frequency", "decay_rate"]


def _as_points(x):
    x = np.asarray(x, dtype=float)
    if x.ndim != 2 or x.shape[1] not in (2, 3):
        raise ValueError(f"positions must have shape (N, 2) or (N, 3), got {x.shape}")
    return x


def _weights(w, n):
    if w is None:
        return np.ones(n)
    w = np.broadcast_to(np.asarray(w, dtype=float), (n,))
    return w


def _wrap(dx, period):
    """Minimum-image of a coordinate difference on a period (dx in [-L/2, L/2))."""
    return dx - period * np.floor(dx / period + 0.5)


def drop_centroid(x, weights=None, period_x=None):
    """Weighted centroid of a drop, periodic x handled; returns ``(centroid, x_unwrapped)``.

    Without ``period_x`` this is the weighted arithmetic mean. With it, the x coordinate is first
    located by the circular mean of the angle theta = 2 pi x / Lx (atan2 of the weighted mean of
    sin and cos), every particle's x is moved to its image nearest that estimate (``x_unwrapped``,
    contiguous, may leave [0, Lx)), and the centroid is the arithmetic mean of the unwrapped
    positions (exact for any shape, unlike the circular mean), reported with x in [0, Lx).
    Valid while the drop spans less than Lx/2 in x around its centroid.
    """
    x = _as_points(x)
    w = _weights(weights, len(x))
    xu = x.copy()
    if period_x is not None:
        L = float(period_x)
        th = 2.0 * np.pi * x[:, 0] / L
        c0 = np.arctan2(np.sum(w * np.sin(th)), np.sum(w * np.cos(th))) * L / (2.0 * np.pi)
        xu[:, 0] = c0 + _wrap(x[:, 0] - c0, L)
    c = np.sum(w[:, None] * xu, axis=0) / np.sum(w)
    if period_x is not None:
        shift = np.floor(c[0] / period_x) * period_x  # report centroid in [0, Lx); keep xu consistent
        c[0] -= shift
        xu[:, 0] -= shift
    return c, xu


def gyration_xz(x, vol=None, period_x=None):
    """Volume-weighted covariance of the drop about its centroid, 2x2 block of axes (0, d-1).

    I = sum_i V_i (r_i - r_c)(r_i - r_c)^T / sum_i V_i restricted to the x-z shear plane.
    Returns ``(I_xz, centroid)``.
    """
    x = _as_points(x)
    w = _weights(vol, len(x))
    c, xu = drop_centroid(x, w, period_x)
    r = (xu - c)[:, [0, x.shape[1] - 1]]
    I = (w[:, None, None] * r[:, :, None] * r[:, None, :]).sum(axis=0) / np.sum(w)
    return I, c


def deformation(x, vol=None, period_x=None):
    """Taylor deformation and inclination of the drop from its shear-plane gyration tensor.

    Paper Figs. 2-3: D = (a - b)/(a + b), inclination angle of the major axis to the flow (x) axis.
    The eigenvalues lam1 >= lam2 of the x-z gyration block (``gyration_xz``) give the semi-axes of the
    equivalent uniform body: a uniform ellipse (d = 2) has lam = a^2/4, b^2/4, so a = 2 sqrt(lam1);
    a uniform ellipsoid (d = 3, one principal axis along y, as in shear with vorticity along y) has
    lam = a^2/5, b^2/5, so a = sqrt(5 lam1).
    Half box (d = 3, drop cut by the symmetry plane y = 0, only y >= 0 present): the x-z block is
    unchanged, since reflecting in y changes neither the x-z distribution nor its x-z moments; only the
    centroid's y is biased (to about 3c/8) and it does not enter the block. Use the result as is.
    Returns dict(D, angle_deg in (-90, 90], a, b, centroid).
    """
    I, c = gyration_xz(x, vol, period_x)
    return shape_of_gyration(I, np.asarray(x).shape[1]) | {"centroid": c}


def shape_of_gyration(I, dim: int) -> dict:
    """D, angle_deg, a and b of the x-z gyration block I of a drop in `dim` dimensions (see deformation)."""
    lam, vec = np.linalg.eigh(I)                    # ascending
    lam = np.clip(lam, 0.0, None)
    k = 4.0 if dim == 2 else 5.0
    a, b = np.sqrt(k * lam[1]), np.sqrt(k * lam[0])
    ang = np.degrees(np.arctan2(vec[1, 1], vec[0, 1]))
    ang = ang + 180.0 if ang <= -90.0 else (ang - 180.0 if ang > 90.0 else ang)
    D = (a - b) / (a + b) if a + b > 0 else 0.0
    return dict(D=float(D), angle_deg=float(ang), a=float(a), b=float(b))


def interface_deformation(x_interface, centroid, period_x=None, band=None):
    """Cross-check of D from the interface: r_max, r_min = max/min distance of interface particles from
    the centroid in the x-z plane; D_iface = (r_max - r_min)/(r_max + r_min) (paper Figs. 2-3).

    d = 3: the section through the centroid is used, i.e. only particles with |y - y_c| < ``band``
    (required; e.g. 1-2 dx). Projecting all interface points onto x-z is wrong: the projection of an
    ellipsoid's surface fills the whole ellipse, so r_min would be ~0. Off-plane particles in the band
    sit on a slightly smaller section (factor sqrt(1 - y^2/c^2)), so r_min is biased low by ~band^2/(2 c^2).
    Half box: pass the centroid with y on the symmetry plane (y_c = 0), not the half body's mean y.
    Interface particles lie about dx/2 inside the true interface; the bias largely cancels in the ratio.
    Returns dict(D_iface, r_max, r_min).
    """
    x = _as_points(x_interface)
    c = np.asarray(centroid, dtype=float)
    r = x - c
    if period_x is not None:
        r[:, 0] = _wrap(r[:, 0], float(period_x))
    if x.shape[1] == 3:
        if band is None:
            raise ValueError("3D interface_deformation needs band (half-width in y about the centroid)")
        r = r[np.abs(r[:, 1]) < band]
    if len(r) == 0:
        return dict(D_iface=np.nan, r_max=np.nan, r_min=np.nan)
    dist = np.hypot(r[:, 0], r[:, -1])
    rmax, rmin = float(dist.max()), float(dist.min())
    return dict(D_iface=(rmax - rmin) / (rmax + rmin), r_max=rmax, r_min=rmin)


def outer_rim(x, centroid, n_sectors, period_x=None, band=None):
    """The outermost particle of each angular sector about the centroid in the x-z plane (3D: of the
    section |y - y_c| < band): points on the drop's boundary, for interface_deformation. Vectorised."""
    r = _as_points(x) - np.asarray(centroid, dtype=float)
    if period_x is not None:
        r[:, 0] = _wrap(r[:, 0], float(period_x))
    if r.shape[1] == 3:
        r = r[np.abs(r[:, 1]) < band]
    if len(r) == 0:
        return r + centroid
    dist = np.hypot(r[:, 0], r[:, -1])
    sector = ((np.arctan2(r[:, -1], r[:, 0]) + np.pi) / (2 * np.pi) * n_sectors).astype(int) % n_sectors
    order = np.lexsort((dist, sector))  # by sector, then distance: the last of each sector is outermost
    last = np.r_[sector[order][1:] != sector[order][:-1], True]
    return r[order[last]] + centroid


def _frame(x, reach, period_x=None):
    """Coordinates and box for a scipy KD-tree, periodic in x when ``period_x`` is given (else box None).
    cKDTree's periodic box wraps every axis, so the other axes are shifted to start at 0 and given a box
    longer than the data by three reaches: no pair within reach is ever found through their wrap."""
    if period_x is None:
        return x, None
    y = x - np.r_[0.0, x[:, 1:].min(axis=0)]
    y[:, 0] = np.mod(y[:, 0], period_x)
    y[:, 0] = np.where(y[:, 0] >= period_x, 0.0, y[:, 0])  # mod can round up to the period itself
    return y, np.r_[period_x, y[:, 1:].max(axis=0) + 3.0 * reach]


def _labels(x, link, period_x=None):
    """Connected-component labels (0..k-1): particles linked when at most ``link`` apart."""
    y, box = _frame(x, link, period_x)
    pairs = cKDTree(y, boxsize=box).query_pairs(link, output_type="ndarray")
    n = len(x)
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    return connected_components(graph, directed=False)[1]


def fragments(x, vol=None, link=None, period_x=None, mirror=None):
    """Break-up detection: connected components of the drop-phase particles, two particles linked when
    at most ``link`` apart (typically 1.5 dx), minimum image in x when ``period_x`` is given (a drop
    split across the periodic boundary is one fragment); scipy's KD-tree pairs and graph components.

    ``mirror=(axis, position)``: the particles are one half of a system symmetric about that plane
    (half box, e.g. ``(1, 0.0)`` for y = 0, particles on one side only). Counts refer to the full
    system: a fragment closer than link/2 to the plane joins its own image (one fragment, twice the
    volume); any other fragment has a separate image (two fragments). Two distinct half-fragments
    are never joined through the plane (the image distance exceeds the direct one).
    Returns dict(n_fragments, largest_fraction = largest volume / total, volumes of the full system sorted
    descending, labels (per particle), main (the label of the largest), label_volume (the volume of one
    fragment of each label in the full system) and multiplicity (2 for a label with a separate mirror image,
    else 1)).
    """
    x = _as_points(x)
    if link is None or link <= 0:
        raise ValueError("fragments needs a positive link length")
    n = len(x)
    w = _weights(vol, n)
    if n == 0:
        return dict(n_fragments=0, largest_fraction=np.nan, volumes=np.zeros(0))
    lab = _labels(x, float(link), period_x)
    label_volume = np.bincount(lab, weights=w)
    multiplicity = np.ones(len(label_volume), dtype=int)
    if mirror is not None:
        axis, pos = mirror
        touch = np.zeros(len(label_volume), dtype=bool)
        touch[lab[np.abs(x[:, axis] - pos) < 0.5 * link]] = True
        label_volume[touch] *= 2.0  # joined with its image
        multiplicity[~touch] = 2  # it and its image
    vols = np.sort(np.repeat(label_volume, multiplicity))[::-1]
    return dict(n_fragments=int(len(vols)), largest_fraction=float(vols[0] / vols.sum()), volumes=vols,
                labels=lab, main=int(np.argmax(label_volume)), label_volume=label_volume,
                multiplicity=multiplicity)


def carrier_labels(x_drop, labels, main, x_carrier, reach, period_x=None):
    """The fragment of each surfactant carrier (a particle with m_s != 0, of either phase): that of its
    nearest drop particle within ``reach``; carriers with none that close count with the main drop.
    ``labels``/``main`` from fragments()."""
    x_drop, x_carrier = _as_points(x_drop), _as_points(x_carrier)
    if len(x_drop) == 0 or len(x_carrier) == 0:
        return np.full(len(x_carrier), main)
    owner = nearest(x_drop, x_carrier, period_x, reach)
    out = np.full(len(x_carrier), main)
    out[owner >= 0] = labels[owner[owner >= 0]]
    return out


def nearest(x_from, x_to, period_x=None, reach=None):
    """For each point of ``x_to``, the index of its nearest point of ``x_from`` (minimum image in x); with
    ``reach``, -1 where none is within it."""
    both = np.concatenate((x_from, x_to))
    y, box = _frame(both, reach if reach else float(np.ptp(both, axis=0).max()) + 1.0, period_x)  # one frame
    dist, index = cKDTree(y[:len(x_from)], boxsize=box).query(y[len(x_from):],
                                                              distance_upper_bound=reach or np.inf)
    return np.where(np.isfinite(dist), index, -1)


def split_position(x_parent, vol, piece, period_x=None):
    """Where a piece left its parent: s = |(p - c) . e| / L, p the midpoint of the piece's closest pair with
    the parent's other particles, c the parent's centroid, e its major axis in the shear plane and L its
    half-length along e (``x_parent``: all the parent's particles now; ``piece``: mask of the piece's).
    0 is the middle (a neck pinching centrally), 1 a tip. Clipped to 1: a thread longer than half the period
    in x has no well-defined centroid, and its midpoint can then project past its half-length."""
    x_parent = _as_points(x_parent)
    I, centre = gyration_xz(x_parent, vol, period_x)
    axis = np.linalg.eigh(I)[1][:, -1]
    rest, own = x_parent[~piece], x_parent[piece]
    j = nearest(rest, own, period_x)
    gap = rest[j] - own
    if period_x is not None:
        gap[:, 0] = _wrap(gap[:, 0], period_x)
    k = int(np.argmin(np.einsum("ij,ij->i", gap, gap)))
    midpoint = own[k] + 0.5 * gap[k]
    plane = [0, x_parent.shape[1] - 1]

    def along(r):  # projection on e of r - c (minimum image in x)
        r = (r - centre)[..., plane]
        if period_x is not None:
            r[..., 0] = _wrap(r[..., 0], period_x)
        return r @ axis

    half = np.abs(along(x_parent)).max()
    return float(min(abs(along(midpoint)) / half, 1.0)) if half > 0 else 0.0


def signed_elongation(x, vol=None, period_x=None):
    """Signed elongation I_xx - I_zz of the shear-plane gyration tensor (``gyration_xz``).

    Positive when the drop is stretched along x; its time series oscillates at the shape-oscillation
    frequency (``oscillation_frequency``), its envelope decays at the damping rate (``decay_rate``).
    """
    I, _ = gyration_xz(x, vol, period_x)
    return float(I[0, 0] - I[1, 1])


def oscillation_frequency(t, signal):
    """Angular frequency omega from the zero crossings of the mean-removed signal.

    Crossing times are found by linear interpolation between samples of opposite sign; consecutive
    crossings are half a period apart. With m >= 2 half periods available, the largest even number of
    them is used (whole periods, so an offset in the removed mean cancels): omega = 2 pi / T with
    T = (t_c[m] - t_c[0]) / (m / 2). With only 2 crossings, omega = pi / (t_c[1] - t_c[0]).
    Returns nan with fewer than 2 crossings.
    """
    t = np.asarray(t, dtype=float)
    s = np.asarray(signal, dtype=float)
    s = s - s.mean()
    k = np.nonzero(((s[:-1] < 0) & (s[1:] >= 0)) | ((s[:-1] > 0) & (s[1:] <= 0)))[0]
    tc = t[k] - s[k] * (t[k + 1] - t[k]) / (s[k + 1] - s[k])
    tc = np.unique(tc)                             # a sample exactly at zero ends one interval only
    if len(tc) < 2:
        return float("nan")
    if len(tc) == 2:
        return float(np.pi / (tc[1] - tc[0]))
    m = (len(tc) - 1) // 2 * 2
    return float(2.0 * np.pi * (m / 2) / (tc[m] - tc[0]))


def decay_rate(t, amplitude):
    """Decay rate gamma of amplitude ~ A0 exp(-gamma t): least-squares fit of log|amplitude| vs t,
    gamma = -slope (positive for decay). Zero or non-finite amplitudes are ignored; nan if < 2 remain.
    Feed it e.g. the peak values |signal| at successive extrema of an oscillation."""
    t = np.asarray(t, dtype=float)
    A = np.abs(np.asarray(amplitude, dtype=float))
    m = np.isfinite(A) & (A > 0) & np.isfinite(t)
    if m.sum() < 2:
        return float("nan")
    slope = np.polyfit(t[m], np.log(A[m]), 1)[0]
    return float(-slope)


def block_standard_error(values, blocks: int = 8) -> float:
    """Standard error of the time mean of a correlated series, from the scatter of `blocks` consecutive block
    means (the samples of a run's diagnostics are correlated over about one time unit, so the plain sample
    error would be too small): std(block means) / sqrt(blocks)."""
    means = np.array([b.mean() for b in np.array_split(np.asarray(values, float), blocks)])
    return float(means.std(ddof=1) / np.sqrt(blocks))
