"""MarginIndex on simple polygons that are not star-shaped about the origin (issue 18): spirals, U-shapes,
combs, a deep bent notch toward the centre, random variants of each, in both orientations.

Against an independent brute force written here: the distance min_k dist(q, segment_k) over all segments
and the even-odd crossing number for the sign, on thousands of points incl. vertices, points on edges,
points next to reflex vertices and at ±1e-7 along the edge normals.  Star-shaped polygons keep the radial
path, and the general rule forced on them gives the same answers; the state round trip covers the new
path; a self-intersecting polygon is refused with a one-line ValueError."""

from __future__ import annotations

import numpy as np
import pytest

from cdpr_stability.domain import MarginIndex
from cdpr_stability.domain.margin import IndexStateError


# ----------------------------------------------------------------------------- independent brute force
def brute_distance(V: np.ndarray, Q: np.ndarray) -> np.ndarray:
    """min over all closed segments [v_k, v_k+1] of the Euclidean distance (projection, clamped)."""
    out = np.empty(len(Q))
    B = np.roll(V, -1, axis=0)
    for s in range(0, len(Q), 500):
        q = Q[s:s + 500]
        best = np.full(len(q), np.inf)
        for a, b in zip(V, B):
            e = b - a
            t = np.clip(((q - a) @ e) / (e @ e), 0.0, 1.0)
            best = np.minimum(best, np.hypot(*(q - a - t[:, None] * e).T))
        out[s:s + 500] = best
    return out


def crossing_number_inside(V: np.ndarray, Q: np.ndarray) -> np.ndarray:
    """Even-odd rule: the horizontal ray from q to +x crosses an odd number of edges (half-open in y)."""
    inside = np.zeros(len(Q), bool)
    for a, b in zip(V, np.roll(V, -1, axis=0)):
        straddle = (a[1] > Q[:, 1]) != (b[1] > Q[:, 1])
        with np.errstate(divide="ignore", invalid="ignore"):
            x_cross = a[0] + (Q[:, 1] - a[1]) * (b[0] - a[0]) / (b[1] - a[1])
        inside ^= straddle & (x_cross > Q[:, 0])
    return inside


# ------------------------------------------------------------------------------------------ polygons
def spiral(turns: float = 1.6, width: float = 0.012, n: int = 160, phase: float = 0.0) -> np.ndarray:
    """A thick Archimedean spiral band: outer edge r = 0.02 + 0.02 θ/π + width forward, inner edge back."""
    th = np.linspace(0.0, turns * 2 * np.pi, n)
    r_in = 0.02 + 0.02 * th / np.pi
    outer = (r_in + width)[:, None] * np.c_[np.cos(th + phase), np.sin(th + phase)]
    inner = r_in[:, None] * np.c_[np.cos(th + phase), np.sin(th + phase)]
    return np.vstack([outer, inner[::-1]])


def u_shape(w: float = 0.1, h: float = 0.1, t: float = 0.025, shift=(0.0, -0.05)) -> np.ndarray:
    """A U (counter-clockwise), its bottom bar across the origin."""
    x0, y0 = shift[0] - w / 2, shift[1]
    P = [(0, 0), (w, 0), (w, h), (w - t, h), (w - t, t), (t, t), (t, h), (0, h)]
    return np.array([(x0 + a, y0 + b) for a, b in P], dtype=float)


def comb(teeth: int = 5, tooth_width: float = 0.025, gap: float = 0.015, base: float = 0.03, tooth: float = 0.08,
         y0: float = -0.015) -> np.ndarray:
    """A comb (counter-clockwise): a base bar [x0, x0 + W] × [y0, y0 + base] across the origin with ``teeth``
    teeth of width ``tooth_width`` and height ``tooth`` upward, ``gap`` apart."""
    W = teeth * tooth_width + (teeth - 1) * gap
    x0, top, floor = -W / 2, y0 + base + tooth, y0 + base
    P = [(x0, y0), (x0 + W, y0), (x0 + W, top)]
    for k in reversed(range(teeth)):
        left = x0 + k * (tooth_width + gap)
        P.append((left, top))
        if k:
            P += [(left, floor), (left - gap, floor), (left - gap, top)]
    return np.array(P, dtype=float)


def notched_disc(n: int = 240, radius: float = 0.1, depth: float = 0.085, half_width: float = 0.05,
                 bend: float = 0.8) -> np.ndarray:
    """A disc with a deep, bent notch from the boundary at angle 0 toward (past) the centre: the notch's
    centre line curves (angle bend·s at depth s), so rays from the centre cross the boundary several times."""
    a = np.linspace(half_width, 2 * np.pi - half_width, n)
    rim = radius * np.c_[np.cos(a), np.sin(a)]
    s = np.linspace(0.0, 1.0, 40)
    centre_r = radius - depth * s
    centre_a = bend * s
    w = 0.45 * half_width * radius * (1 - 0.7 * s)
    c = centre_r[:, None] * np.c_[np.cos(centre_a), np.sin(centre_a)]
    normal = np.c_[-np.sin(centre_a), np.cos(centre_a)]
    lower = c - w[:, None] * normal
    upper = c + w[:, None] * normal
    return np.vstack([rim, lower, upper[::-1]])


def random_polygons(rng: np.random.Generator) -> dict[str, np.ndarray]:
    shapes = {"spiral": spiral(), "u": u_shape(), "comb": comb(), "notch": notched_disc()}
    for i in range(3):
        shapes[f"spiral {i}"] = spiral(rng.uniform(1.1, 2.2), rng.uniform(0.006, 0.015), int(rng.integers(60, 260)),
                                       rng.uniform(0, 2 * np.pi))
        shapes[f"comb {i}"] = comb(int(rng.integers(2, 8)), rng.uniform(0.01, 0.04), rng.uniform(0.002, 0.03),
                                   rng.uniform(0.02, 0.04), rng.uniform(0.02, 0.1))
        shapes[f"notch {i}"] = notched_disc(int(rng.integers(40, 400)), 0.1, rng.uniform(0.05, 0.095),
                                            rng.uniform(0.03, 0.08), rng.uniform(-1.2, 1.2))
        c, s = np.cos(a := rng.uniform(0, 2 * np.pi)), np.sin(a)
        shapes[f"u {i}"] = u_shape(shift=(rng.uniform(-0.03, 0.03), rng.uniform(-0.08, -0.03))) @ np.array([[c, s], [-s, c]])
    return shapes


def query_points(V: np.ndarray, rng: np.random.Generator) -> dict[str, np.ndarray]:
    E = np.roll(V, -1, axis=0) - V
    Ein = np.roll(E, 1, axis=0)
    span = float(np.max(np.abs(V)))
    normal = np.c_[E[:, 1], -E[:, 0]] / np.hypot(E[:, 0], E[:, 1])[:, None]
    mid = V + rng.uniform(0.05, 0.95, (len(V), 1)) * E
    area2 = np.sum(V[:, 0] * np.roll(V[:, 1], -1) - np.roll(V[:, 0], -1) * V[:, 1])
    reflex = np.sign(area2) * (Ein[:, 0] * E[:, 1] - Ein[:, 1] * E[:, 0]) < 0
    R = V[reflex]
    ang = rng.uniform(0, 2 * np.pi, (len(R), 8))
    near_reflex = (R[:, None, :] + np.stack([np.cos(ang), np.sin(ang)], -1)
                   * np.array([1e-3, 1e-5, 1e-7, 1e-9])[rng.integers(0, 4, ang.shape)][..., None]).reshape(-1, 2)
    return {
        "uniform": rng.uniform(-1.3 * span, 1.3 * span, (4000, 2)),
        "vertices": V.copy(),
        "on edges": mid,
        "normal +1e-7": mid + 1e-7 * normal,
        "normal -1e-7": mid - 1e-7 * normal,
        "near reflex": near_reflex if len(R) else np.zeros((0, 2)),
        "far": rng.uniform(-1, 1, (200, 2)) * 10 * span,
    }


def _check(ix: MarginIndex, V: np.ndarray, Q: np.ndarray, name: str) -> None:
    sd, _, near = ix.query(Q)
    d = brute_distance(V, Q)
    scale = float(np.max(np.abs(V)))
    # exact distance: the same minimum over the same segments, up to the last bits of one formula vs another
    ulps = 1e-15 * np.maximum(d, scale)      # a few ulps
    assert np.all(np.abs(np.abs(sd) - d) <= ulps), name
    assert np.all(np.abs(np.hypot(*(near - Q).T) - np.abs(sd)) <= ulps), name
    away = d > 1e-12 * scale
    truth = crossing_number_inside(V, Q)
    wrong = np.flatnonzero(away & ((sd > 0) != truth))
    assert len(wrong) == 0, f"{name}: sign wrong at {Q[wrong[:5]].tolist()}"
    # inside(), the scalar paths and the signs agree everywhere (also on the boundary)
    assert np.array_equal(ix.inside(Q), sd > 0), name
    step = max(1, len(Q) // 400)
    for i in range(0, len(Q), step):
        s1, k1, nx, ny = ix.query_point(*Q[i])
        assert s1 == sd[i] or (np.isnan(s1) and np.isnan(sd[i])), (name, Q[i])
        assert ix.inside_point(*Q[i]) == (sd[i] > 0), (name, Q[i])


@pytest.mark.parametrize("orientation", [1, -1])
def test_non_star_shaped_polygons_against_brute_force(orientation):
    rng = np.random.default_rng(18)
    shapes = random_polygons(rng)
    for name, V in shapes.items():
        V = V if orientation == 1 else V[::-1].copy()
        ix = MarginIndex(V, np.ones(len(V), np.int64))
        assert not ix.star_shaped, name
        assert ix.orientation == orientation, name
        points = query_points(V, rng)
        for what, Q in points.items():
            _check(ix, V, Q, f"{name} / {what}")
        # a vertex is on the boundary: distance 0, not inside
        sd = ix.query(V)[0]
        assert np.all(sd == 0.0) and not ix.inside(V).any(), name


def test_points_in_the_notch_and_beyond_it():
    """The point that the radial test gets wrong: in the notch on the ray from the centre (outside), and
    on the same ray beyond the notch (inside again); the bin's segment alone cannot tell them apart."""
    V = square_with_slot()
    ix = MarginIndex(V, np.ones(len(V), np.int64))
    in_slot, beyond, centre = (0.035, 0.0), (0.07, 0.0), (0.0, 0.0)
    assert ix.query_point(*in_slot)[0] == pytest.approx(-0.005, abs=1e-15)
    assert ix.query_point(*beyond)[0] == pytest.approx(0.03, abs=1e-15)
    assert ix.query_point(*centre)[0] == pytest.approx(0.03, abs=1e-15)
    radial = ix._inside_bins(np.array([in_slot[0], beyond[0]]), np.array([0.0, 0.0]))[0]
    assert radial.tolist() != [False, True]     # the old rule is wrong on one of them: the test can fail


def square_with_slot() -> np.ndarray:
    """[−0.1, 0.1]² minus the slot x ∈ [0.03, 0.04], y ≥ −0.03 entering from the top (counter-clockwise)."""
    return np.array([[-0.1, -0.1], [0.1, -0.1], [0.1, 0.1], [0.04, 0.1], [0.04, -0.03], [0.03, -0.03],
                     [0.03, 0.1], [-0.1, 0.1]])


def star_polygons(rng: np.random.Generator) -> list[np.ndarray]:
    out = []
    for n in (24, 300, 1500):
        th = np.sort(rng.uniform(0, 2 * np.pi, n))
        r = 0.1 * (1 + 0.4 * np.sin(3 * th) + 0.1 * rng.uniform(-1, 1, n))
        out.append(r[:, None] * np.c_[np.cos(th), np.sin(th)])
    return out


def test_star_shaped_keep_the_radial_path_and_the_general_rule_agrees():
    rng = np.random.default_rng(7)
    for V in star_polygons(rng) + [star_polygons(rng)[1][::-1].copy()]:
        K = rng.integers(1, 5, len(V))
        ix = MarginIndex(V, K)
        assert ix.star_shaped
        general = MarginIndex(V, K)
        general._setup_general_sign()          # the same polygon through the nearest-segment rule
        for what, Q in query_points(V, rng).items():
            a, b = ix.query(Q), general.query(Q)
            assert np.array_equal(np.abs(a[0]), np.abs(b[0])) and np.array_equal(a[1], b[1])
            assert np.array_equal(a[2], b[2])
            d = brute_distance(V, Q)
            away = d > 1e-12
            assert np.array_equal((a[0] > 0)[away], (b[0] > 0)[away]), what
            assert np.array_equal((a[0] > 0)[away], crossing_number_inside(V, Q)[away]), what
            for i in range(0, len(Q), max(1, len(Q) // 50)):
                assert general.query_point(*Q[i])[0] == b[0][i]


def test_repeated_vertices_are_zero_length_edges_skipped_by_the_vertex_rule():
    """Each vertex of a non-star polygon doubled (zero-length edges, incl. at reflex vertices): the same
    distances and signs as the polygon without the repeats, against the brute force."""
    rng = np.random.default_rng(3)
    for V in (notched_disc(80), comb(4), u_shape()):
        doubled = np.repeat(V, 2, axis=0)
        ix, plain = MarginIndex(doubled, np.ones(len(doubled), np.int64)), MarginIndex(V, np.ones(len(V), np.int64))
        for what, Q in query_points(V, rng).items():
            _check(ix, V, Q, f"doubled / {what}")
            assert np.array_equal(ix.query(Q)[0], plain.query(Q)[0]), what


def test_state_round_trip_on_the_general_path():
    V = notched_disc()
    K = np.arange(len(V)) % 3 + 1
    ix = MarginIndex(V, K)
    state = ix.state()
    restored = MarginIndex.from_state(V, K, state)
    assert not restored.star_shaped and restored.orientation == ix.orientation
    Q = np.random.default_rng(1).uniform(-0.12, 0.12, (3000, 2))
    for a, b in zip(ix.query(Q), restored.query(Q)):
        assert np.array_equal(a, b)
    # the spot check covers the sign: an index whose sign rule is broken is not restored
    broken = dict(state)
    original = MarginIndex._sides
    try:
        MarginIndex._sides = lambda self, x, y, seg, t: ~original(self, x, y, seg, t)
        with pytest.raises(IndexStateError, match="sign"):
            MarginIndex.from_state(V, K, broken)
    finally:
        MarginIndex._sides = original


@pytest.mark.parametrize("V, what", [
    (np.array([[0, 0], [1, 1], [1, 0], [0, 1.0]]), "orientation"),                          # bow tie, area 0
    (np.array([[0, 0], [2, 0], [2, 2], [0.5, -1], [0, 2.0]]), "intersect"),                  # crossing edges
    (np.array([[-1, -1], [1, -1], [1, 1], [0, 1], [0, -1], [-1, 1.0]]), "intersect"),        # touching a vertex
    (np.array([[-1, -1], [1, -1], [1, 1], [0, 1], [0, 2], [0, 0.5], [-1, 1.0]]), "fold back"),  # spike
])
def test_self_intersecting_polygon_is_refused_in_one_line(V, what):
    with pytest.raises(ValueError, match=what) as err:
        MarginIndex(V, np.ones(len(V), np.int64))
    assert "\n" not in str(err.value) and str(err.value).startswith("boundary polygon")
