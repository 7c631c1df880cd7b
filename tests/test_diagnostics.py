"""Tests of tisph.analysis.diagnostics on synthetic lattice drops with known shape (pure numpy, fast).

Tolerances were measured on the lattices used here (cell-centred square/cubic lattices, body not aligned
with the lattice): at dx = 0.02 (2D) the errors are |dD/D| <= 0.3 %, |d angle| <= 0.09 deg,
|da|, |db| <= 0.0015; at dx = 0.05 (3D, full and half ellipsoid identical) |dD/D| <= 0.5 %, |d angle| <= 0.09 deg,
|da|, |db| <= 0.002. The asserted bounds are about 2-4x those.
"""
import numpy as np
import pytest

from tisph.analysis.diagnostics import (
    block_standard_error,
    carrier_labels,
    decay_rate,
    deformation,
    drop_centroid,
    fragments,
    interface_deformation,
    oscillation_frequency,
    signed_elongation,
)

A, B, C = 1.3, 0.8, 0.9
D_EXACT = (A - B) / (A + B)


def lattice(n, dx, d):
    g = (np.arange(n) + 0.5 - n / 2) * dx
    return np.stack(np.meshgrid(*([g] * d), indexing="ij"), axis=-1).reshape(-1, d)


def ellipse(a, b, deg, dx, centre=(0.0, 0.0), extent=3.0):
    """Cell-centred lattice points inside an ellipse with semi-axes a, b, major axis at deg to x."""
    p = lattice(int(round(extent / dx)), dx, 2)
    th = np.radians(deg)
    u = np.cos(th) * p[:, 0] + np.sin(th) * p[:, 1]
    w = -np.sin(th) * p[:, 0] + np.cos(th) * p[:, 1]
    inside = (u / a) ** 2 + (w / b) ** 2 < 1
    return p[inside] + np.asarray(centre), p, inside


def ellipsoid(a, b, c, deg, dx, half=False):
    """Lattice points inside an ellipsoid, semi-axes a, b in the x-z plane (major at deg to x), c along y."""
    p = lattice(int(round(3.0 / dx)), dx, 3)
    th = np.radians(deg)
    u = np.cos(th) * p[:, 0] + np.sin(th) * p[:, 2]
    w = -np.sin(th) * p[:, 0] + np.cos(th) * p[:, 2]
    inside = (u / a) ** 2 + (p[:, 1] / c) ** 2 + (w / b) ** 2 < 1
    if half:
        inside &= p[:, 1] > 0
    return p[inside]


def disc(r, dx, centre):
    p = lattice(int(np.ceil(2 * r / dx)) + 2, dx, 2)
    return p[np.hypot(p[:, 0], p[:, 1]) < r] + np.asarray(centre)


def check(res, deg, tol_D=0.01, tol_ang=0.3, tol_ab=0.005):
    assert abs(res["D"] / D_EXACT - 1) < tol_D, res
    assert abs(res["angle_deg"] - deg) < tol_ang, res
    assert abs(res["a"] - A) < tol_ab and abs(res["b"] - B) < tol_ab, res


# --- deformation -----------------------------------------------------------------------------------

@pytest.mark.parametrize("deg", [0.0, 30.0, -20.0, 90.0])
def test_ellipse_deformation(deg):
    dx = 0.02
    x, _, _ = ellipse(A, B, deg, dx)
    res = deformation(x, np.full(len(x), dx * dx))
    check(res, deg)
    assert np.allclose(res["centroid"], 0.0, atol=1e-3)


def test_angle_range_and_circle():
    x, _, _ = ellipse(A, B, -89.0, 0.02)
    assert abs(deformation(x)["angle_deg"] + 89.0) < 0.3
    x, _, _ = ellipse(A, B, 91.0, 0.02)          # 91 deg == -89 deg, must be reported in (-90, 90]
    assert abs(deformation(x)["angle_deg"] + 89.0) < 0.3
    x = disc(1.0, 0.02, (0.0, 0.0))
    res = deformation(x)
    assert res["D"] < 2e-3 and abs(res["a"] - 1.0) < 3e-3


def test_ellipse_straddling_periodic_boundary():
    dx, L = 0.02, 4.0
    x0, _, _ = ellipse(A, B, 30.0, dx, centre=(0.1, 0.3))
    x = x0.copy()
    x[:, 0] = np.mod(x[:, 0], L)                  # split: part near x = 0, part near x = L
    assert x[:, 0].max() > L - 1.0 and x[:, 0].min() < 1.0
    c, xu = drop_centroid(x, None, period_x=L)
    assert np.allclose(c, x0.mean(axis=0), atol=1e-9)
    assert np.allclose(xu, x0, atol=1e-9)
    res = deformation(x, None, period_x=L)
    check(res, 30.0)
    wrong = deformation(x)                        # without the wrap the result must be wrong
    assert abs(wrong["D"] - D_EXACT) > 0.1


def test_asymmetric_drop_centroid_periodic():
    # half disc (flat side at x = 0.05) straddling x = 0: the circular mean of the angle alone is biased,
    # the centroid must be the arithmetic mean of the unwrapped body
    L = 2.0
    x0 = disc(0.8, 0.02, (0.05, 0.0))
    x0 = x0[x0[:, 0] > 0.05]
    x0[:, 0] -= 0.6
    x = x0.copy()
    x[:, 0] = np.mod(x[:, 0], L)
    c, xu = drop_centroid(x, None, period_x=L)
    assert abs(c[0] - np.mod(x0[:, 0].mean(), L)) < 1e-12
    assert np.allclose(deformation(x, None, L)["a"], deformation(x0)["a"], atol=1e-12)


def test_centroid_wraps_into_box():
    L = 4.0
    x0, _, _ = ellipse(A, B, 0.0, 0.04, centre=(-0.2, 0.0))
    c, xu = drop_centroid(np.mod(x0, [L, 1e9]), None, period_x=L)
    assert 0.0 <= c[0] < L and abs(c[0] - (L - 0.2)) < 1e-9
    assert abs(xu[:, 0].mean() - c[0]) < 1e-9


def test_weights_matter():
    x, _, _ = ellipse(A, B, 0.0, 0.04)
    w = np.where(x[:, 0] > 0, 3.0, 1.0)
    c, _ = drop_centroid(x, w)
    assert c[0] > 0.2


@pytest.mark.parametrize("deg", [30.0, -20.0])
def test_ellipsoid_deformation(deg):
    x = ellipsoid(A, B, C, deg, 0.05)
    check(deformation(x, None), deg, tol_ab=0.008)


def test_half_ellipsoid_same_as_full():
    full = deformation(ellipsoid(A, B, C, 30.0, 0.05))
    half = deformation(ellipsoid(A, B, C, 30.0, 0.05, half=True))
    check(half, 30.0, tol_ab=0.008)
    for k in ("D", "angle_deg", "a", "b"):
        assert abs(half[k] - full[k]) < 1e-9
    assert half["centroid"][1] > 0.25             # the half body's y centroid is off the plane (~3c/8)


def test_signed_elongation():
    x, _, _ = ellipse(A, B, 0.0, 0.02)
    assert abs(signed_elongation(x) - (A ** 2 - B ** 2) / 4) < 3e-3
    x, _, _ = ellipse(A, B, 90.0, 0.02)
    assert abs(signed_elongation(x) + (A ** 2 - B ** 2) / 4) < 3e-3
    x = ellipsoid(A, B, C, 0.0, 0.05)
    assert abs(signed_elongation(x) - (A ** 2 - B ** 2) / 5) < 5e-3


# --- interface cross-check -------------------------------------------------------------------------

def interface_points_2d(a, b, deg, dx):
    """Drop lattice points with at least one of the 4 lattice neighbours outside the ellipse."""
    n = int(round(3.0 / dx))
    _, _, inside = ellipse(a, b, deg, dx)
    m = inside.reshape(n, n)
    pad = np.pad(m, 1)
    outside_nb = ~pad[:-2, 1:-1] | ~pad[2:, 1:-1] | ~pad[1:-1, :-2] | ~pad[1:-1, 2:]
    p = lattice(n, dx, 2).reshape(n, n, 2)
    return p[m & outside_nb]


def test_interface_deformation_2d_periodic():
    dx, L = 0.02, 4.0
    xi = interface_points_2d(A, B, 30.0, dx) + [0.1, 0.0]
    xi[:, 0] = np.mod(xi[:, 0], L)
    res = interface_deformation(xi, [0.1, 0.0], period_x=L)
    assert abs(res["r_max"] - A) < dx and abs(res["r_min"] - B) < dx
    assert abs(res["D_iface"] - D_EXACT) < 0.015      # staircase interface: measured 0.009 at dx = 0.02


def test_interface_deformation_3d_band():
    dx = 0.05
    full = ellipsoid(A, B, C, 0.0, dx)
    # interface = drop points whose distance to the surface (in ellipsoidal measure) is below ~1 dx
    rho = np.sqrt((full[:, 0] / A) ** 2 + (full[:, 1] / C) ** 2 + (full[:, 2] / B) ** 2)
    xi = full[rho > 1 - dx / B]
    res = interface_deformation(xi, [0.0, 0.0, 0.0], band=1.01 * dx)
    assert abs(res["r_max"] - A) < 2 * dx and abs(res["r_min"] - B) < 2 * dx
    assert abs(res["D_iface"] - D_EXACT) < 0.015      # measured 0.008 at dx = 0.05
    with pytest.raises(ValueError):
        interface_deformation(xi, [0.0, 0.0, 0.0])


# --- fragments -------------------------------------------------------------------------------------

DX = 0.02
LINK = 1.5 * DX


def test_fragments_single_and_two_and_three():
    one = disc(0.3, DX, (0, 0))
    res = fragments(one, None, LINK)
    assert res["n_fragments"] == 1 and res["largest_fraction"] == 1.0
    two = np.vstack([disc(0.3, DX, (0, 0)), disc(0.2, DX, (1.0, 0.1))])
    res = fragments(two, np.full(len(two), DX * DX), LINK)
    n1 = len(disc(0.3, DX, (0, 0)))
    assert res["n_fragments"] == 2
    assert abs(res["largest_fraction"] - n1 / len(two)) < 1e-12
    assert np.isclose(res["volumes"].sum(), len(two) * DX * DX)
    three = np.vstack([disc(0.3, DX, (0, 0)), disc(0.2, DX, (1.0, 0.1)), disc(0.1, DX, (0.5, -0.6))])
    assert fragments(three, None, LINK)["n_fragments"] == 3


def test_fragments_touching_and_near_gap():
    # two lattice discs whose lattice points are one dx apart at the contact: one fragment
    a = disc(0.3, DX, (0, 0))
    b = a + [0.6 + DX, 0]                         # rightmost of a and leftmost of b are ~2 dx apart
    gap = np.min(np.abs(b[:, 0].min() - a[:, 0].max()))
    assert gap > LINK                             # separate
    assert fragments(np.vstack([a, b]), None, LINK)["n_fragments"] == 2
    b = b - [gap - DX, 0]                         # now exactly one lattice spacing apart: touching
    assert fragments(np.vstack([a, b]), None, LINK)["n_fragments"] == 1


def test_fragments_across_periodic_boundary():
    L = 2.0
    x = disc(0.3, DX, (0.05, 0.0))
    x[:, 0] = np.mod(x[:, 0], L)
    assert fragments(x, None, LINK, period_x=L)["n_fragments"] == 1
    assert fragments(x, None, LINK)["n_fragments"] == 2  # without the wrap it looks split
    # a thread spanning the whole period plus a separate drop
    thread = np.c_[np.arange(0, L, DX) + DX / 2, np.full(int(round(L / DX)), 0.5)]
    both = np.vstack([thread, disc(0.2, DX, (1.0, -0.5))])
    assert fragments(both, None, LINK, period_x=L)["n_fragments"] == 2


def ring(r_in, r_out, dx, centre):
    """Lattice points in an annulus: a stand-in for the interface band around a disc."""
    p = lattice(int(np.ceil(2 * r_out / dx)) + 2, dx, 2)
    r = np.hypot(p[:, 0], p[:, 1])
    return p[(r >= r_in) & (r < r_out)] + np.asarray(centre)


def shed(drop, frag, carriers, mass, period_x=None):
    owner = carrier_labels(drop, frag["labels"], frag["main"], carriers, 3 * DX, period_x=period_x)
    return mass[owner != frag["main"]].sum() / mass.sum()


def test_carriers_follow_the_nearest_fragment():
    """A main drop and a satellite, each wrapped in a band of surfactant carriers (both phases: the band
    reaches inside and outside): the shed share is exactly the satellite band's mass, also across the
    periodic boundary; with no satellite it is 0."""
    main, sat = disc(0.3, DX, (0.0, 0.0)), disc(0.1, DX, (0.7, 0.0))
    band_main, band_sat = ring(0.25, 0.34, DX, (0.0, 0.0)), ring(0.05, 0.14, DX, (0.7, 0.0))  # within 2 dx
    drop = np.vstack([main, sat])
    frag = fragments(drop, None, LINK)
    carriers = np.vstack([band_main, band_sat])
    mass = np.r_[np.full(len(band_main), 1.0), np.full(len(band_sat), 3.0)]
    expected = 3.0 * len(band_sat) / mass.sum()
    assert frag["n_fragments"] == 2 and np.sum(frag["labels"] == frag["main"]) == len(main)
    assert shed(drop, frag, carriers, mass) == pytest.approx(expected)
    L = 2.0  # the same, shifted so that the satellite sits across x = L
    wrap = lambda x: np.c_[np.mod(x[:, 0] + 1.35, L), x[:, 1]]  # noqa: E731
    frag_p = fragments(wrap(drop), None, LINK, period_x=L)
    assert shed(wrap(drop), frag_p, wrap(carriers), mass, period_x=L) == pytest.approx(expected)
    alone = fragments(main, None, LINK)
    assert shed(main, alone, band_main, mass[:len(band_main)]) == 0.0
    far = carrier_labels(main, alone["labels"], alone["main"], np.array([[5.0, 5.0]]), 3 * DX)
    assert far.tolist() == [alone["main"]]  # no drop particle within reach: counted with the main drop


def test_fragments_mirror_half_box():
    # half box y >= 0: a drop on the plane is one fragment, a satellite off it has a mirror twin
    dx = 0.05
    p = lattice(40, dx, 3)
    p = p[p[:, 1] > 0]
    main = p[np.linalg.norm(p, axis=1) < 0.4]
    sat = p[np.linalg.norm(p - [0.0, 0.6, 0.0], axis=1) < 0.15]
    x = np.vstack([main, sat])
    res = fragments(x, None, 1.5 * dx, mirror=(1, 0.0))
    assert res["n_fragments"] == 3
    assert np.isclose(res["volumes"][0], 2 * len(main)) and np.isclose(res["volumes"][1], len(sat))
    assert np.isclose(res["largest_fraction"], 2 * len(main) / (2 * len(main) + 2 * len(sat)))
    assert fragments(x, None, 1.5 * dx)["n_fragments"] == 2


def brute_components(x, link, period=None):
    d = x[:, None, :] - x[None, :, :]
    if period is not None:
        d[..., 0] -= period * np.round(d[..., 0] / period)
    adj = np.einsum("ijk,ijk->ij", d, d) < link ** 2
    lab = -np.ones(len(x), int)
    k = 0
    for s in range(len(x)):
        if lab[s] >= 0:
            continue
        stack = [s]
        lab[s] = k
        while stack:
            u = stack.pop()
            for v in np.nonzero(adj[u] & (lab < 0))[0]:
                lab[v] = k
                stack.append(v)
        k += 1
    return k


@pytest.mark.parametrize("d,period", [(2, None), (2, 1.0), (3, None), (3, 1.0)])
def test_fragments_match_brute_force(d, period):
    rng = np.random.default_rng(1 + d)
    x = rng.random((600, d))
    link = 0.06 if d == 2 else 0.12
    assert fragments(x, None, link, period_x=period)["n_fragments"] == brute_components(x, link, period)


def test_fragments_100k_sheet():
    n = 317
    g = (np.arange(n) + 0.5) / n
    x = np.stack(np.meshgrid(g, g, indexing="ij"), -1).reshape(-1, 2)
    x = x[np.abs(x[:, 1] - 0.5) > 2.0 / n]        # cut the sheet into two slabs
    res = fragments(x, None, 1.5 / n, period_x=1.0)
    assert res["n_fragments"] == 2 and np.bincount(res["labels"]).min() > 0.4 * len(x)


# --- time signals ----------------------------------------------------------------------------------

@pytest.mark.parametrize("phase", [0.0, 0.4, 1.3])
def test_oscillation_frequency_damped_cosine(phase):
    # measured |error| <= 0.12 % for gamma/omega = 0.03 (bias of the mean removal on a decaying signal)
    omega, gamma = 2.7, 0.08
    t = np.arange(0.0, 30.0, 2 * np.pi / omega / 9.3)   # ~9 samples per period, not commensurate
    s = 0.3 + np.exp(-gamma * t) * np.cos(omega * t + phase)
    w = oscillation_frequency(t, s)
    assert abs(w / omega - 1) < 0.005


def test_oscillation_frequency_few_crossings():
    t = np.linspace(0, 1, 50)
    assert np.isnan(oscillation_frequency(t, t))                       # 1 crossing
    assert np.isnan(oscillation_frequency(t, np.ones_like(t)))         # none
    t = np.linspace(0, 2 * np.pi, 400, False)                         # cos: 2 crossings -> half period
    assert abs(oscillation_frequency(t, 5.0 + np.cos(t)) - 1.0) < 1e-4
    # 3 crossings of sin(t) - mean (mean = 0.21 here): half periods are unequal (0.43 pi vs 1.14 pi ...),
    # but crossings 0 and 2 are exactly one period apart, so the whole-period estimate is exact
    t = np.linspace(0, 2.9 * np.pi, 400)
    assert abs(oscillation_frequency(t, np.sin(t)) - 1.0) < 1e-4
    t = np.linspace(0, 3.4 * np.pi, 600)                               # 4 crossings: use 0 and 2 only
    assert abs(oscillation_frequency(t, np.sin(t)) - 1.0) < 1e-4


def test_decay_rate():
    t = np.linspace(0, 5, 20)
    assert abs(decay_rate(t, 2.0 * np.exp(-0.7 * t)) - 0.7) < 1e-12
    assert abs(decay_rate(t, -2.0 * np.exp(-0.7 * t)) - 0.7) < 1e-12    # uses |amplitude|
    assert abs(decay_rate(t, np.exp(0.3 * t)) + 0.3) < 1e-12             # growth -> negative rate
    assert np.isnan(decay_rate([0.0], [1.0]))


def test_block_standard_error_of_white_and_correlated_noise():
    """White noise: the block error is the plain standard error of the mean, sigma / sqrt(n) (within the scatter of
    8 blocks, ~25 %); a slow oscillation over the window makes it much larger than the plain one, which is why
    the time means use it."""
    rng = np.random.default_rng(1)
    white = rng.normal(0.0, 2.0, 4000)
    assert block_standard_error(white) == pytest.approx(2.0 / np.sqrt(4000), rel=0.5)
    t = np.linspace(0, 1, 4000)
    slow = np.sin(2 * np.pi * 1.5 * t) + rng.normal(0.0, 0.01, 4000)
    assert block_standard_error(slow) > 20 * slow.std() / np.sqrt(4000)
