"""Signed distance to the usable-domain boundary: exact, O(1)–O(log N) per query, scalar and vectorised.

d(q) = ± min_k dist(q, segment_k), + inside (|q| < r_U(θ_q)), − outside.

Structure (built once, numpy): a polar cell decomposition of the disc |q| < R (R = 4 max|v|) whose angular
edges are the sorted vertex angles (bin b = [a_b, a_{b+1}], the bin of the ray through q) and whose
cells carry an *exact superset* of the segments that can be nearest anywhere in the cell.  Cells are
split (in angle along the vertex bins, or in radius) top-down until at most K candidate segment groups
remain; a child's candidates are a subset of its parent's, so the build is O(#cells · K).

Exactness (candidate pruning).  For a boundary point p* and a segment s,
    f_s(q) = dist(q, s)² − |q − p*|² = min_{p ∈ s} (|p|² − |p*|² − 2 q·(p − p*))
is a minimum of affine functions of q, hence concave, so its minimum over a convex polygon is attained at
a polygon vertex.  Each polar cell is enclosed in a convex polygon (inner chord, radial edges, outer
tangent chords, slightly inflated); if f_s > tol at all its vertices, every point of the cell is strictly
nearer to p* than to s and s is dropped.  p* runs over the nearest boundary points of the cell centre and
of the polygon vertices (computed over the parent's candidates, which contain the true nearest segment of
any point of the parent).  Ties are never dropped, so min over the leaf's candidates = min over all
segments, and ties are resolved to the lowest segment index as in a brute force.  Outside the disc the
query uses chunks of ⌈√N⌉ consecutive segments with bounding circles (lower bound |q−c|−ρ against the
distance to a chunk's first vertex), then the exact distance over the surviving chunks.

The sign.  The boundary is a closed simple polygon; its orientation o = sign(signed area) (+1
counter-clockwise) is taken from the shoelace formula, so either orientation is accepted.  At construction
the index detects whether the polygon is *star-shaped about the origin*: every vertex off the origin and the
vertex angles strictly monotone once around (each wrapped increment Δ_i = arg(v_{i+1}) − arg(v_i) ∈ (0, π),
or all in (−π, 0), summing to ±2π).  Then every ray from the origin crosses the boundary once, the polygon is
simple, and the sign is the fast inside test on the segment of the ray's bin (q on the origin's side of it).
Otherwise (a notch toward the centre, a spiral, a comb, …) the polygon is checked to be simple — no two
non-adjacent edges touch, no two adjacent edges fold back onto each other (x-sweep over edge bounding boxes,
floating-point orientation tests), else ``ValueError`` — and the sign comes, in O(1), from the nearest segment
s = [A, A + E] and its clamped parameter t, with cross(a, b) = a_x b_y − a_y b_x:
    0 < t < 1 (nearest point interior to s):  inside ⇔ o · cross(E, q − A) > 0;
    t ∈ {0, 1} (nearest point a vertex v, incoming edge e⁻, outgoing edge e⁺, zero-length edges skipped):
        convex or straight vertex (o · cross(e⁻, e⁺) ≥ 0):  inside ⇔ o · cross(e⁻, q − v) > 0 ∧ o · cross(e⁺, q − v) > 0,
        reflex vertex (o · cross(e⁻, e⁺) < 0):             inside ⇔ o · cross(e⁻, q − v) > 0 ∨ o · cross(e⁺, q − v) > 0.
This is exact for any simple polygon because the nearest point is exact (q lies in the normal cone of its
nearest point, where the rule decides unambiguously).  Ties: several nearest points (q on the medial axis)
give the same answer, the lowest segment index is used; a point on the boundary (d = 0, all crosses 0) is
*not* inside (margin −0.0), as on the star-shaped path.  On both paths ``inside`` and the sign of the margin agree,
and every point with |q| ≥ max|v| is outside.

Persistence.  The cell decomposition is the only costly part of the build (0.15 s PID / 0.3 s PD); it is a
pure function of (vertices, kinds, leaf size, radius factor), so :meth:`MarginIndex.state` exports it as a
few integer/float arrays and :meth:`MarginIndex.from_state` restores it in milliseconds.  A restored index
is used only if its format, the fingerprint of the polyline it was built for and the digest of its arrays
all match, its arrays are structurally valid, and a spot check agrees with a brute force; otherwise
:class:`IndexStateError` says why (the caller rebuilds).
"""

from __future__ import annotations

import hashlib
import math
from bisect import bisect_right
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from .kinds import BoundaryKind

_TWO_PI = 2.0 * math.pi
_POOL: ThreadPoolExecutor | None = None
_BLOCK = 8192          # queries per block of the vectorised path (cache-sized), blocks run on 2 threads
#: Version of the arrays of :meth:`MarginIndex.state`; bump it whenever the cell build changes its output.
INDEX_FORMAT = 1
_STATE_ARRAYS = ("lcnt", "cand", "bp_r", "bp_leaf", "bin_off")
_SPOT_CHECKS = 64      # queries compared with a brute force when a stored index is restored (~4 ms)


class IndexStateError(ValueError):
    """A stored margin index cannot be used (other format, other polyline, corrupt or inconsistent)."""


def _pool() -> ThreadPoolExecutor:
    global _POOL
    if _POOL is None:
        _POOL = ThreadPoolExecutor(max_workers=2, thread_name_prefix="margin")
    return _POOL


def _seg_d2(px, py, ax, ay, ex, ey, ie2):
    """(squared distance, clamped parameter) from points (px, py) to segments A + t E, t ∈ [0, 1]."""
    u = px - ax
    v = py - ay
    t = (u * ex + v * ey) * ie2
    np.clip(t, 0.0, 1.0, out=t)
    dx = u - t * ex
    dy = v - t * ey
    return dx * dx + dy * dy, t


class MarginIndex:
    """Precomputed structure for :meth:`query` over one closed simple polygon with kinds (star-shaped about
    the origin: the fast radial sign; any other simple polygon: the nearest segment's sign rule, see the
    module docstring; a self-intersecting one raises ``ValueError``).

    ``k`` is accepted for backward compatibility and ignored; ``leaf_size`` is the number of candidate
    segment groups at which a cell stops being split (default max(10, 10 √(N/1000))).  ``_cells`` (the
    validated output of a previous :meth:`_build_cells`) is how :meth:`from_state` skips the build."""

    def __init__(self, vertices: np.ndarray, kinds: np.ndarray, k: int = 6, *, leaf_size: int | None = None,
                 radius_factor: float = 4.0, _cells: tuple | None = None) -> None:
        V = self.V = np.ascontiguousarray(vertices, dtype=float)
        self.kinds = np.asarray(kinds, dtype=np.int64)
        N = self.N = len(V)
        self.E = np.roll(V, -1, axis=0) - V
        E2 = np.sum(self.E * self.E, axis=1)
        self.E2 = np.maximum(E2, 1e-300)
        self.ie2 = np.where(E2 > 0, 1.0 / np.where(E2 > 0, E2, 1.0), 0.0)
        ang = np.arctan2(V[:, 1], V[:, 0])
        order = np.argsort(ang, kind="stable")
        self._a = np.concatenate([ang[order], [ang[order][0] + 2 * np.pi]])
        self._P = np.vstack([V[order], V[order][:1]])
        self.rmax = float(np.max(np.hypot(V[:, 0], V[:, 1])))
        self.R = radius_factor * self.rmax
        #: beyond this radius a query is answered on the point scaled back to it (see :meth:`query`)
        self._r_huge = 1e6 * self.R
        self.K = int(leaf_size) if leaf_size else max(10, int(math.ceil(10 * math.sqrt(N / 1000.0))))
        self.radius_factor = float(radius_factor)
        self._cols = np.ascontiguousarray(np.stack([V[:, 0], V[:, 1], self.E[:, 0], self.E[:, 1], self.ie2]))
        #: True: star-shaped about the origin, the radial sign; False: the nearest segment's sign rule
        self.star_shaped = _star_shaped(V)
        if not self.star_shaped:
            self._setup_general_sign()
        if _cells is None:
            _cells = self._build_cells()
        self._set_cells(*_cells)
        self._build_chunks()
        self._build_python()

    def _setup_general_sign(self) -> None:
        """Orientation, per-vertex incident edges (zero-length edges skipped) and convexity for the sign
        rule of a simple polygon that is not star-shaped; refuses a polygon that is not simple."""
        V, E, N = self.V, self.E, self.N
        nonzero = np.sum(E * E, axis=1) > 0.0
        if int(nonzero.sum()) < 3:
            raise ValueError(f"boundary polygon is degenerate: {int(nonzero.sum())} distinct vertices (need 3)")
        area2 = float(np.sum(V[:, 0] * np.roll(V[:, 1], -1) - np.roll(V[:, 0], -1) * V[:, 1]))
        if not (math.isfinite(area2) and area2 != 0.0):
            raise ValueError("boundary polygon has no orientation (zero or non-finite signed area)")
        _check_simple(V[nonzero])
        #: +1 counter-clockwise, −1 clockwise (sign of the shoelace area)
        self.orientation = 1.0 if area2 > 0.0 else -1.0
        nz = np.flatnonzero(nonzero)
        # outgoing edge of vertex i: the first non-zero edge j ≥ i (cyclically); incoming: the last j < i
        pos = np.searchsorted(nz, np.arange(N), side="left")
        e_out = nz[pos % len(nz)]
        e_in = nz[(pos - 1) % len(nz)]
        o = self.orientation
        ein, eout = E[e_in], E[e_out]
        self._ein = np.ascontiguousarray(o * ein)      # orientation folded in: "left" is o·cross > 0
        self._eout = np.ascontiguousarray(o * eout)
        self._reflex = o * (ein[:, 0] * eout[:, 1] - ein[:, 1] * eout[:, 0]) < 0.0
        self._oE = np.ascontiguousarray(o * E)
        self._vert_l = list(zip(V[:, 0].tolist(), V[:, 1].tolist(), self._ein[:, 0].tolist(),
                                self._ein[:, 1].tolist(), self._eout[:, 0].tolist(), self._eout[:, 1].tolist(),
                                self._reflex.tolist()))
        self._oE_l = self._oE.tolist()
        # from here on the sign comes from _sides / _side1 (the bin's radial test is not used)
        self.star_shaped = False

    def _sides(self, x: np.ndarray, y: np.ndarray, seg: np.ndarray, t: np.ndarray) -> np.ndarray:
        """Inside mask of points whose nearest boundary point is V[seg] + t E[seg] (the sign rule)."""
        A = self.V[seg]
        oE = self._oE[seg]
        u, v = x - A[:, 0], y - A[:, 1]
        inside = oE[:, 0] * v - oE[:, 1] * u > 0.0
        at_vertex = (t <= 0.0) | (t >= 1.0)
        if at_vertex.any():
            w = np.flatnonzero(at_vertex)
            vi = np.where(t[w] <= 0.0, seg[w], (seg[w] + 1) % self.N)
            px, py = x[w] - self.V[vi, 0], y[w] - self.V[vi, 1]
            left_in = self._ein[vi, 0] * py - self._ein[vi, 1] * px > 0.0
            left_out = self._eout[vi, 0] * py - self._eout[vi, 1] * px > 0.0
            inside[w] = np.where(self._reflex[vi], left_in | left_out, left_in & left_out)
        return inside

    def _side1(self, x: float, y: float, s: int, t: float) -> bool:
        """:meth:`_sides` of one point in Python floats."""
        if 0.0 < t < 1.0:
            ax, ay = self._seg_l[s][0], self._seg_l[s][1]
            ex, ey = self._oE_l[s]
            return ex * (y - ay) - ey * (x - ax) > 0.0
        vx, vy, ix, iy, ox, oy, reflex = self._vert_l[s if t <= 0.0 else (s + 1) % self.N]
        px, py = x - vx, y - vy
        left_in = ix * py - iy * px > 0.0
        left_out = ox * py - oy * px > 0.0
        return (left_in or left_out) if reflex else (left_in and left_out)

    # ------------------------------------------------------------------------------------ persistence
    def state(self) -> dict[str, np.ndarray]:
        """The cell decomposition as plain arrays (npz-storable, no pickle), sealed by a fingerprint of the
        polyline and a digest of the arrays; :meth:`from_state` is its inverse."""
        if self.N >= 2**31 or len(self._cand) >= 2**31:
            raise ValueError("index too large for int32 state arrays")
        arrays = {"lcnt": self._lcnt.astype(np.int32), "cand": self._cand.astype(np.int32),
                  "bp_r": self._bp_r.astype(np.float64), "bp_leaf": self._bp_leaf.astype(np.int32),
                  "bin_off": self._bin_off.astype(np.int32)}
        return {**arrays, "format": np.array(INDEX_FORMAT), "leaf_size": np.array(self.K),
                "radius_factor": np.array(self.radius_factor),
                "fingerprint": np.array(_fingerprint(self.V, self.kinds, self.K, self.radius_factor)),
                "digest": np.array(_digest(arrays))}

    @classmethod
    def from_state(cls, vertices: np.ndarray, kinds: np.ndarray, state: dict[str, np.ndarray]) -> "MarginIndex":
        """The index of (vertices, kinds) restored from :meth:`state` — identical to a fresh build.

        Raises :class:`IndexStateError` unless the state has this format, was built for exactly these
        vertices and kinds (fingerprint), its arrays are intact (digest) and consistent, and 64 queries
        (vertices, midpoints, inside and outside points) match a brute force over all segments."""
        missing = sorted({*_STATE_ARRAYS, "format", "leaf_size", "radius_factor", "fingerprint", "digest"}
                         - set(state))
        if missing:
            raise IndexStateError(f"margin index state lacks {', '.join(missing)}")
        if int(state["format"]) != INDEX_FORMAT:
            raise IndexStateError(f"margin index format {int(state['format'])}, this code reads {INDEX_FORMAT}")
        V = np.ascontiguousarray(vertices, dtype=float)
        kd = np.asarray(kinds, dtype=np.int64)
        K, factor = int(state["leaf_size"]), float(state["radius_factor"])
        if str(state["fingerprint"]) != _fingerprint(V, kd, K, factor):
            raise IndexStateError("margin index was built for another polyline (fingerprint mismatch)")
        arrays = {k: np.asarray(state[k]) for k in _STATE_ARRAYS}
        if str(state["digest"]) != _digest(arrays):
            raise IndexStateError("margin index arrays are corrupt (digest mismatch)")
        cells = _checked_cells(arrays, len(V))
        index = cls(V, kd, leaf_size=K, radius_factor=factor, _cells=cells)
        index._spot_check()
        return index

    def _spot_check(self) -> None:
        """Signed distances of a fixed query set against the brute force min_k dist(q, segment_k)."""
        rng = np.random.default_rng(0)
        n = _SPOT_CHECKS // 4
        pick = np.linspace(0, self.N - 1, n).astype(np.int64)
        Q = np.vstack([self.V[pick], self.V[pick] + 0.5 * self.E[pick],
                       rng.uniform(-1.2 * self.rmax, 1.2 * self.rmax, (2 * n, 2))])
        sd = self.query(Q)[0]
        d = np.abs(sd)
        brute = np.sqrt(np.min(_seg_d2(Q[:, :1], Q[:, 1:], self.V[None, :, 0], self.V[None, :, 1],
                                       self.E[None, :, 0], self.E[None, :, 1], self.ie2[None])[0], axis=1))
        if not np.all(np.abs(d - brute) <= 1e-12 * max(self.rmax, 1e-300)):
            raise IndexStateError("margin index disagrees with a brute force (spot check)")
        # the sign (either path) against the crossing number, where the point is clearly off the boundary
        off = brute > 1e-9 * max(self.rmax, 1e-300)
        if not np.array_equal(sd[off] > 0.0, _crossing_inside(self.V, Q[off])):
            raise IndexStateError("margin index sign disagrees with a crossing-number test (spot check)")

    # ------------------------------------------------------------------------------------------ build
    def _groups(self) -> np.ndarray:
        """Group id per segment: runs of consecutive segments within a tiny extent (vertex clusters, e.g.
        at cusp tips) count as one candidate for the leaf criterion."""
        L = np.sqrt(self.E2)
        tiny = 0.02 * float(np.median(L))
        g = np.empty(self.N, np.int64)
        gid, acc = 0, 0.0
        for i, li in enumerate(L.tolist()):   # O(N) once
            acc += li
            if acc > tiny:
                gid += 1
                acc = li
            g[i] = gid
        return g

    def _build_cells(self) -> tuple[np.ndarray, ...]:
        """(candidate counts per leaf, candidates, per-bin radial breakpoints, their leaves, bin offsets)."""
        V, E, ie2, a, N, K = self.V, self.E, self.ie2, self._a, self.N, self.K
        R, rmax = self.R, self.rmax
        grp = self._groups()
        L = np.sqrt(self.E2)
        eps = max(0.1 * float(np.median(L)), 1e-9 * rmax)   # smallest cell extent
        tol2 = 1e-12 * R * R
        G = min(8, N)
        edges = np.linspace(0, N, G + 1).round().astype(np.int64)
        k0, k1 = edges[:-1], edges[1:]
        r0, r1 = np.zeros(G), np.full(G, R)
        pc, ps = np.repeat(np.arange(G), N), np.tile(np.arange(N), G)
        out = []
        while len(k0):
            n = len(k0)
            t0, t1 = a[k0] - 1e-12, a[k1] + 1e-12
            dth = t1 - t0
            ri = np.maximum(r0 * (1 - 1e-9) - 1e-12 * rmax, 0.0)
            ro = r1 * (1 + 1e-9) + 1e-12 * rmax
            big = dth >= 0.999 * np.pi
            m = np.where(big, 1, np.maximum(1, np.ceil(dth / 0.25))).astype(np.int64)
            mm = int(m.max())
            nv = mm + 3
            PX, PY = np.empty((n, nv + 1)), np.empty((n, nv + 1))
            tm, rm = 0.5 * (t0 + t1), 0.5 * (ri + ro)
            PX[:, 0], PY[:, 0] = rm * np.cos(tm), rm * np.sin(tm)          # reference point (not a vertex)
            PX[:, 1], PY[:, 1] = ri * np.cos(t0), ri * np.sin(t0)
            PX[:, 2], PY[:, 2] = ri * np.cos(t1), ri * np.sin(t1)
            frac = np.minimum(np.arange(mm + 1)[None, :], m[:, None]) / m[:, None]
            th = t0[:, None] + frac * dth[:, None]
            roc = ro / np.cos(0.5 * dth / m)
            PX[:, 3:], PY[:, 3:] = roc[:, None] * np.cos(th), roc[:, None] * np.sin(th)
            if big.any():
                b = np.flatnonzero(big)
                PX[b, 1:] = np.resize(np.array([-1.0, 1.0, 1.0, -1.0]), nv)[None] * ro[b, None]
                PY[b, 1:] = np.resize(np.array([-1.0, -1.0, 1.0, 1.0]), nv)[None] * ro[b, None]
            ax, ay, ex, ey, ie = V[ps, 0], V[ps, 1], E[ps, 0], E[ps, 1], ie2[ps]
            P = len(ps)
            starts = np.flatnonzero(np.r_[True, pc[1:] != pc[:-1]])
            pos = np.arange(P)
            D2, comps = [], []
            for v in range(nv + 1):
                d2, t = _seg_d2(PX[pc, v], PY[pc, v], ax, ay, ex, ey, ie)
                mn = np.minimum.reduceat(d2, starts)
                f = np.minimum.reduceat(np.where(d2 == mn[pc], pos, P), starts)
                comps.append((ax[f] + t[f] * ex[f], ay[f] + t[f] * ey[f]))
                D2.append(d2)
            dom = np.zeros(P, bool)
            for px, py in comps:
                dj = np.ones(P, bool)
                for v in range(1, nv + 1):
                    c = (PX[:, v] - px) ** 2 + (PY[:, v] - py) ** 2
                    dj &= D2[v] > c[pc] + tol2
                dom |= dj
            keep = ~dom
            pc, ps = pc[keep], ps[keep]
            cnt = np.bincount(pc, minlength=n)
            newg = np.r_[True, (pc[1:] != pc[:-1]) | (grp[ps][1:] != grp[ps][:-1])]
            ngrp = np.bincount(pc[newg], minlength=n)
            wth, wr = ro * (a[k1] - a[k0]), r1 - r0
            can_th = (k1 - k0) > 1
            # stop at the smallest extent, or when only radial splits remain on a cell already thinner
            # radially than wide (a single vertex bin far out: radial splits no longer separate candidates)
            tiny = ((wr < eps) & (~can_th | (wth < eps))) | (~can_th & (wr < 0.25 * wth))
            leaf = (ngrp <= K) | tiny
            lf = np.flatnonzero(leaf)
            lmask = leaf[pc]
            out.append((k0[lf], k1[lf], r0[lf], r1[lf], cnt[lf], ps[lmask]))
            split = np.flatnonzero(~leaf)
            if not len(split):
                break
            rank = np.full(n, -1)
            rank[split] = np.arange(len(split))
            msk = ~lmask
            pc, ps = rank[pc[msk]], ps[msk]
            cid = (2 * pc[:, None] + np.arange(2)[None]).ravel()
            o = np.argsort(cid, kind="stable")
            pc, ps = cid[o], np.repeat(ps, 2)[o]
            sk0, sk1, sr0, sr1 = k0[split], k1[split], r0[split], r1[split]
            sth = can_th[split] & (wth[split] >= wr[split])
            km, rmid = (sk0 + sk1) // 2, 0.5 * (sr0 + sr1)
            k0 = np.c_[sk0, np.where(sth, km, sk0)].ravel()
            k1 = np.c_[np.where(sth, km, sk1), sk1].ravel()
            r0 = np.c_[sr0, np.where(sth, sr0, rmid)].ravel()
            r1 = np.c_[np.where(sth, sr1, rmid), sr1].ravel()
        lk0, lk1, lr0, lr1, lcnt = (np.concatenate([o_[i] for o_ in out]) for i in range(5))
        cand = np.concatenate([o_[5] for o_ in out]).astype(np.int64)
        # per bin: sorted radial breakpoints r0 of the leaves covering it → leaf id
        w = lk1 - lk0
        lid = np.repeat(np.arange(len(lk0)), w)
        bins = np.repeat(lk0 - np.r_[0, np.cumsum(w)[:-1]], w) + np.arange(int(w.sum()))
        o = np.lexsort((lr0[lid], bins))
        return lcnt, cand, lr0[lid][o], lid[o], np.searchsorted(bins[o], np.arange(N + 1))

    def _set_cells(self, lcnt: np.ndarray, cand: np.ndarray, bp_r: np.ndarray, bp_leaf: np.ndarray,
                   bin_off: np.ndarray) -> None:
        """Install a cell decomposition and derive its lookup tables (cheap, vectorised)."""
        lcnt = np.asarray(lcnt, dtype=np.int64)
        self.n_leaves = len(lcnt)
        self._off = np.r_[0, np.cumsum(lcnt)]
        self._cand = np.asarray(cand, dtype=np.int64)
        self._lcnt = lcnt
        self._bp_r = np.ascontiguousarray(bp_r, dtype=np.float64)
        self._bp_leaf = np.asarray(bp_leaf, dtype=np.int64)
        self._bin_off = np.asarray(bin_off, dtype=np.int64)
        # padded candidate tables by tier: a leaf with c candidates goes to the narrowest width ≥ c
        widths = np.array([w for w in (4, 6, 8, 10, 12, 14, 16, 20, 24, 28, 32, 40, 48, 64) if w < lcnt.max()]
                          + [int(lcnt.max())])
        tier = np.searchsorted(widths, lcnt)
        self._tier = tier
        self._tier_row = np.empty(self.n_leaves, np.int64)
        self._tabs = []
        for t in np.unique(tier).tolist():
            lv = np.flatnonzero(tier == t)
            self._tier_row[lv] = np.arange(len(lv))
            self._tabs.append((t, self._pad(lv, int(widths[t]))))

    def _pad(self, leaves: np.ndarray, width: int) -> np.ndarray:
        """(len(leaves), width) candidate table, short rows padded with their last candidate."""
        cnt = self._lcnt[leaves]
        j = np.minimum(np.arange(width)[None, :], cnt[:, None] - 1)
        return self._cand[self._off[leaves][:, None] + j]

    def _build_chunks(self) -> None:
        N = self.N
        B = self._B = max(8, int(math.ceil(math.sqrt(N))))
        nC = (N + B - 1) // B
        c = np.arange(nC)[:, None]
        idx = np.minimum(c * B + np.arange(B + 1)[None, :], np.minimum((c + 1) * B, N)) % N   # chunk vertices
        P = self.V[idx]
        lo, hi = P.min(axis=1), P.max(axis=1)
        self._cc = 0.5 * (lo + hi)
        self._crad = np.max(np.hypot(*(P - self._cc[:, None, :]).transpose(2, 0, 1)), axis=1) * (1 + 1e-12) + 1e-15
        self._cfirst = self.V[np.arange(nC) * B]
        self._nC = nC

    def _build_python(self) -> None:
        self._a_l = self._a.tolist()
        self._P_l = self._P.tolist()
        self._bp_l = self._bp_r.tolist()
        self._bpleaf_l = self._bp_leaf.tolist()
        self._binoff_l = self._bin_off.tolist()
        self._off_l = self._off.tolist()
        self._cand_l = self._cand.tolist()
        self._seg_l = list(zip(*(c.tolist() for c in self._cols)))
        self._kinds_l = self.kinds.tolist()

    # ------------------------------------------------------------------------------------------ inside
    def inside(self, Q: np.ndarray) -> np.ndarray:
        """q strictly inside the polygon (O(log N) per point): star-shaped, |q| < r_U(θ_q) with r_U the
        polygon's exact radial function; otherwise the sign of :meth:`query` (the nearest segment's rule)."""
        Q = np.atleast_2d(np.asarray(Q, dtype=float))
        if not self.star_shaped:
            return self.query(Q)[0] > 0.0
        return self._inside_bins(Q[:, 0], Q[:, 1])[0]

    def _inside_bins(self, x, y):
        """(inside mask, vertex bin): the side of the bin's segment; False beyond ``rmax`` (where the cross
        products of a huge point could overflow) and for non-finite points."""
        with np.errstate(over="ignore", invalid="ignore"):
            inside, k = self._inside_bins_raw(x, y)
            return inside & (np.hypot(x, y) < self.rmax), k

    def _bins(self, x, y):
        """Vertex bin of the ray through each point (sorted vertex angles a_k ≤ θ_q < a_{k+1})."""
        t = np.arctan2(y, x)
        t = np.where(t < self._a[0], t + 2 * np.pi, t)
        return np.clip(np.searchsorted(self._a, t, side="right") - 1, 0, self.N - 1)

    def _inside_bins_raw(self, x, y):
        t = np.arctan2(y, x)
        t = np.where(t < self._a[0], t + 2 * np.pi, t)
        k = np.clip(np.searchsorted(self._a, t, side="right") - 1, 0, self.N - 1)
        A, B = self._P[k], self._P[k + 1]
        ex, ey = B[:, 0] - A[:, 0], B[:, 1] - A[:, 1]
        # q inside iff it is on the origin's side of the segment's line: sign((B−A)×(q−A)) = sign((B−A)×(0−A))
        cq = ex * (y - A[:, 1]) - ey * (x - A[:, 0])
        c0 = ex * (-A[:, 1]) - ey * (-A[:, 0])
        return cq * c0 > 0, k

    # ------------------------------------------------------------------------------------------ query
    def query(self, Q) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(signed distance (M,), kind codes (M,), nearest boundary points (M, 2)) for references Q (M, 2).

        Any float input is answered without an exception or a numpy warning: a non-finite coordinate gives
        (nan, NONE, (nan, nan)); a point beyond 10⁶ R (R = 4 max|v|, e.g. 1e308) takes the nearest boundary
        point of its direction at 10⁶ R (the support point to ~1e-6 max|v|) and the distance −|q − p|, a large
        negative margin (relative error ~1e-12), −inf only if |q − p| exceeds the float range."""
        Q = np.asarray(Q, dtype=float)
        if Q.size == 2:
            x, y = Q.reshape(2).tolist()
            sd, kind, nx, ny = self._query1(x, y)
            return np.array([sd]), np.array([kind], dtype=np.int64), np.array([[nx, ny]])
        Q = np.atleast_2d(Q)
        M = len(Q)
        if M >= 2 * _BLOCK:
            blocks = [Q[i:i + _BLOCK] for i in range(0, M, _BLOCK)]
            parts = list(_pool().map(self._query_many, blocks))
            return tuple(np.concatenate([p[i] for p in parts]) for i in range(3))
        return self._query_many(Q)

    def query_point(self, x: float, y: float) -> tuple[float, int, float, float]:
        """(signed distance, kind code, nearest x, nearest y) of one reference, in Python scalars: the
        :meth:`query` of a single point without its array wrapping (the monitor's per-request call)."""
        return self._query1(float(x), float(y))

    def inside_point(self, x: float, y: float) -> bool:
        """:meth:`inside` of one finite point, in Python floats (no array, no numpy warning for any
        magnitude: beyond ``rmax`` a point is outside without a test)."""
        if not math.hypot(x, y) < self.rmax:
            return False
        if not self.star_shaped:
            return self._query1(x, y)[0] > 0.0
        return self._bin_inside1(x, y)[1]

    def _bin_inside1(self, x: float, y: float) -> tuple[int, bool]:
        """(vertex bin k of the ray through (x, y), q on the origin's side of the bin's segment)."""
        a = self._a_l
        t = math.atan2(y, x)
        if t < a[0]:
            t += _TWO_PI
        k = bisect_right(a, t) - 1
        if k > self.N - 1:
            k = self.N - 1
        elif k < 0:
            k = 0
        Ax, Ay = self._P_l[k]
        Bx, By = self._P_l[k + 1]
        ex, ey = Bx - Ax, By - Ay
        return k, (ex * (y - Ay) - ey * (x - Ax)) * (ex * (-Ay) - ey * (-Ax)) > 0

    def _query1(self, x: float, y: float):
        """Scalar path in Python floats (same formulas as the vectorised path, bit-identical results; on the
        general path the bin's radial test is computed and overridden by :meth:`_side1`)."""
        r = math.hypot(x, y)
        if not r < self.R:                       # far, or not finite
            if not math.isfinite(x) or not math.isfinite(y):
                return math.nan, int(BoundaryKind.NONE), math.nan, math.nan
            return self._far1(x, y, r)
        k, inside = self._bin_inside1(x, y)
        j = bisect_right(self._bp_l, r, self._binoff_l[k], self._binoff_l[k + 1]) - 1
        leaf = self._bpleaf_l[j]
        seg = self._seg_l
        best, bs, bt = math.inf, 0, 0.0
        for s in self._cand_l[self._off_l[leaf]:self._off_l[leaf + 1]]:
            ax, ay, ex, ey, ie = seg[s]
            u = x - ax
            v = y - ay
            t = (u * ex + v * ey) * ie
            if t < 0.0:
                t = 0.0
            elif t > 1.0:
                t = 1.0
            dx = u - t * ex
            dy = v - t * ey
            d2 = dx * dx + dy * dy
            if d2 < best:
                best, bs, bt = d2, s, t
        ax, ay, ex, ey, _ = seg[bs]
        kind = self._kinds_l[bs] if bt < 0.5 else self._kinds_l[(bs + 1) % self.N]
        d = math.sqrt(best)
        if not self.star_shaped:      # the nearest segment's rule replaces the bin's radial test
            inside = r < self.rmax and self._side1(x, y, bs, bt)
        return (d if inside else -d), kind, ax + bt * ex, ay + bt * ey

    def _far1(self, x: float, y: float, r: float):
        """One point outside the cell disc (it is outside the domain): the exact nearest segment by one
        vectorised pass over all of them, min_k dist(q, s_k) with ties to the lowest k (as :meth:`_far`),
        ~10x cheaper for a single point than the chunked path; beyond 1e6 R the nearest point of the same
        direction at 1e6 R, and −|q − p| (−inf past the float range)."""
        px, py = x, y
        if not r <= self._r_huge:
            scale = self._r_huge / r
            px, py = x * scale, y * scale
        c = self._cols
        d2, t = _seg_d2(px, py, c[0], c[1], c[2], c[3], c[4])
        s = int(np.argmin(d2))
        ts = float(t[s])
        ax, ay, ex, ey, _ = self._seg_l[s]
        nx, ny = ax + ts * ex, ay + ts * ey
        kind = self._kinds_l[s] if ts < 0.5 else self._kinds_l[(s + 1) % self.N]
        if r <= self._r_huge:
            return -math.sqrt(float(d2[s])), kind, nx, ny
        try:
            return -math.hypot(x - nx, y - ny), kind, nx, ny
        except OverflowError:
            return -math.inf, kind, nx, ny

    def _query_many(self, Q: np.ndarray):
        M = len(Q)
        x, y = np.ascontiguousarray(Q[:, 0]), np.ascontiguousarray(Q[:, 1])
        star = self.star_shaped
        if star:
            inside, k = self._inside_bins(x, y)
        else:
            with np.errstate(invalid="ignore"):
                k = self._bins(x, y)
        with np.errstate(over="ignore"):
            r = np.hypot(x, y)
        best = np.full(M, np.nan)
        bseg = np.zeros(M, np.int64)
        bt = np.zeros(M)
        near = r < self.R
        ni = np.flatnonzero(near)
        if len(ni):
            leaf = self._locate(k[ni], r[ni])
            tier = self._tier[leaf]
            one = len(self._tabs) == 1
            for t, tab in self._tabs:
                sel = slice(None) if one else np.flatnonzero(tier == t)
                rows = ni[sel]
                if len(rows):
                    best[rows], bseg[rows], bt[rows] = self._min_over(x[rows], y[rows],
                                                                      tab[self._tier_row[leaf[sel]]])
        finite = np.isfinite(x) & np.isfinite(y)
        fi = np.flatnonzero(~near & finite & (r <= self._r_huge))
        if len(fi):
            best[fi], bseg[fi], bt[fi] = self._far(x[fi], y[fi])
        hi = np.flatnonzero(finite & ~(r <= self._r_huge))
        if len(hi):      # beyond 1e6 R: the nearest point of the same direction at 1e6 R (no overflow)
            with np.errstate(under="ignore"):    # a subnormal coordinate of a huge point scales to 0
                s = self._r_huge / r[hi]
                _, bseg[hi], bt[hi] = self._far(x[hi] * s, y[hi] * s)
        kind = np.where(bt < 0.5, self.kinds[bseg], self.kinds[(bseg + 1) % self.N])
        nearp = self.V[bseg] + bt[:, None] * self.E[bseg]
        d = np.sqrt(best)
        if len(hi):
            with np.errstate(over="ignore"):     # |q − p| beyond the float range: −inf, documented
                d[hi] = np.hypot(x[hi] - nearp[hi, 0], y[hi] - nearp[hi, 1])
        bad = ~finite
        if bad.any():
            kind[bad] = int(BoundaryKind.NONE)
            nearp[bad] = np.nan
        if not star:     # the nearest segment's rule, only where a point can be inside (|q| < max|v|)
            inside = r < self.rmax
            ins = np.flatnonzero(inside)
            inside[ins] = self._sides(x[ins], y[ins], bseg[ins], bt[ins])
        return np.where(inside, d, -d), kind, nearp

    def _locate(self, k: np.ndarray, r: np.ndarray) -> np.ndarray:
        """Leaf of each (bin, radius): vectorised binary search in the bin's sorted radial breakpoints."""
        lo = self._bin_off[k]
        hi = self._bin_off[k + 1]
        bp = self._bp_r
        while True:
            act = lo < hi
            if not act.any():
                break
            mid = (lo + hi) >> 1
            go = act & (bp[np.minimum(mid, len(bp) - 1)] <= r)
            lo = np.where(go, mid + 1, lo)
            hi = np.where(act & ~go, mid, hi)
        return self._bp_leaf[lo - 1]

    def _min_over(self, x, y, tab):
        """Exact min over the candidate table rows (M, W); ties → first column (lowest segment index)."""
        c = self._cols
        ax, ay, ex, ey, ie = (np.take(c[i], tab) for i in range(5))
        u = x[:, None] - ax
        v = y[:, None] - ay
        t = u * ex
        t += v * ey
        t *= ie
        np.clip(t, 0.0, 1.0, out=t)
        ex *= t
        ey *= t
        u -= ex
        v -= ey
        u *= u
        v *= v
        u += v
        j = np.argmin(u, axis=1)
        rows = np.arange(len(x))
        return u[rows, j], tab[rows, j], t[rows, j]

    def _far(self, x, y):
        """Exact nearest segment for points outside the cell disc (chunk bounding circles)."""
        dc = np.hypot(x[:, None] - self._cc[None, :, 0], y[:, None] - self._cc[None, :, 1])
        ub = np.min(np.hypot(x[:, None] - self._cfirst[None, :, 0], y[:, None] - self._cfirst[None, :, 1]), axis=1)
        qi, ci = np.nonzero(dc - self._crad[None] <= ub[:, None] * (1 + 1e-12))
        segs = np.minimum(ci[:, None] * self._B + np.arange(self._B)[None], self.N - 1)
        c = self._cols
        d2, t = _seg_d2(x[qi][:, None], y[qi][:, None], c[0][segs], c[1][segs], c[2][segs], c[3][segs], c[4][segs])
        j = np.argmin(d2, axis=1)
        rows = np.arange(len(qi))
        pd2, pseg, pt = d2[rows, j], segs[rows, j], t[rows, j]
        o = np.lexsort((pseg, pd2, qi))
        first = o[np.r_[True, qi[o][1:] != qi[o][:-1]]]
        return pd2[first], pseg[first], pt[first]


def _star_shaped(V: np.ndarray) -> bool:
    """Every vertex off the origin and the vertex angles strictly monotone once around: the wrapped
    increments Δ_i = arg(v_{i+1}) − arg(v_i) ∈ (−π, π] all in (0, π) (or all in (−π, 0)) with Σ Δ_i = ±2π.
    Each edge then lies in its own open angular sector, so the polygon is simple, contains the origin, and
    every ray from the origin crosses it exactly once."""
    if len(V) < 3 or not np.all(np.isfinite(V)) or np.any(np.hypot(V[:, 0], V[:, 1]) == 0.0):
        return False
    ang = np.arctan2(V[:, 1], V[:, 0])
    d = np.angle(np.exp(1j * (np.roll(ang, -1) - ang)))       # wrapped to (−π, π]
    turns = float(np.sum(d)) / _TWO_PI
    if np.all((d > 0.0) & (d < np.pi)):
        return abs(turns - 1.0) < 1e-6
    if np.all((d < 0.0) & (d > -np.pi)):
        return abs(turns + 1.0) < 1e-6
    return False


def _check_simple(W: np.ndarray) -> None:
    """ValueError (one line) unless the closed polygon W (no repeated consecutive vertices) is simple:
    two non-adjacent edges must not touch (closed segments; orientation tests in floating point), two
    adjacent edges must not fold back onto each other (collinear and opposite).  Candidate pairs come from
    an x-sweep over the edges' bounding boxes, in chunks (memory bounded)."""
    M = len(W)
    A = W
    B = np.roll(W, -1, axis=0)
    E = B - A
    # adjacent edges i, i+1 share W[i+1]: they overlap iff collinear and backtracking
    En = np.roll(E, -1, axis=0)
    fold = (E[:, 0] * En[:, 1] - E[:, 1] * En[:, 0] == 0.0) & (np.sum(E * En, axis=1) < 0.0)
    if fold.any():
        i = int(np.flatnonzero(fold)[0])
        x, y = W[(i + 1) % M]
        raise ValueError(f"boundary polygon is not simple: edges {i} and {(i + 1) % M} fold back at ({x:.6g}, {y:.6g})")
    xlo, xhi = np.minimum(A[:, 0], B[:, 0]), np.maximum(A[:, 0], B[:, 0])
    ylo, yhi = np.minimum(A[:, 1], B[:, 1]), np.maximum(A[:, 1], B[:, 1])
    order = np.argsort(xlo, kind="stable")
    xs = xlo[order]
    hi = np.searchsorted(xs, xhi[order], side="right")         # sorted positions p < q < hi[p] overlap in x
    count = np.maximum(hi - np.arange(M) - 1, 0)
    start = 0
    while start < M:
        stop = start + 1
        budget = int(count[start])
        while stop < M and budget + int(count[stop]) <= 2_000_000:
            budget += int(count[stop])
            stop += 1
        p = np.repeat(np.arange(start, stop), count[start:stop])
        if len(p):
            first = np.repeat(np.cumsum(np.r_[0, count[start:stop]])[:-1], count[start:stop])
            q = p + 1 + (np.arange(len(p)) - first)
            i, j = order[p], order[q]
            i, j = np.minimum(i, j), np.maximum(i, j)
            keep = (j - i != 1) & ~((i == 0) & (j == M - 1)) & (ylo[i] <= yhi[j]) & (ylo[j] <= yhi[i])
            i, j = i[keep], j[keep]

            def orient(P, Q, R):
                return np.sign((Q[:, 0] - P[:, 0]) * (R[:, 1] - P[:, 1]) - (Q[:, 1] - P[:, 1]) * (R[:, 0] - P[:, 0]))

            hit = ((orient(A[i], B[i], A[j]) * orient(A[i], B[i], B[j]) <= 0)
                   & (orient(A[j], B[j], A[i]) * orient(A[j], B[j], B[i]) <= 0))
            if hit.any():
                a, b = int(i[hit][0]), int(j[hit][0])
                raise ValueError(f"boundary polygon is not simple: edges {a} and {b} intersect "
                                 f"(near ({A[a, 0]:.6g}, {A[a, 1]:.6g}))")
        start = stop


def _crossing_inside(V: np.ndarray, Q: np.ndarray) -> np.ndarray:
    """Even-odd crossing number of the horizontal ray to +x from each point over all edges (O(M N))."""
    A, B = V[None, :, :], np.roll(V, -1, axis=0)[None, :, :]
    qx, qy = Q[:, None, 0], Q[:, None, 1]
    straddle = (A[..., 1] > qy) != (B[..., 1] > qy)
    with np.errstate(divide="ignore", invalid="ignore"):
        xc = A[..., 0] + (qy - A[..., 1]) * (B[..., 0] - A[..., 0]) / (B[..., 1] - A[..., 1])
    return (np.sum(straddle & (xc > qx), axis=1) % 2) == 1


def _fingerprint(V: np.ndarray, kinds: np.ndarray, leaf_size: int, radius_factor: float) -> str:
    """sha256 of what the cell decomposition is a function of (format, vertices, kinds, build settings)."""
    h = hashlib.sha256(f"margin-index/{INDEX_FORMAT}/{len(V)}/{int(leaf_size)}/{float(radius_factor)!r}".encode())
    h.update(np.ascontiguousarray(V, dtype="<f8").tobytes())
    h.update(np.ascontiguousarray(kinds, dtype="<i8").tobytes())
    return h.hexdigest()


def _digest(arrays: dict[str, np.ndarray]) -> str:
    """sha256 of the state arrays (names, dtypes, shapes, little-endian bytes)."""
    h = hashlib.sha256()
    for name in _STATE_ARRAYS:
        a = np.asarray(arrays[name])
        h.update(f"{name}/{a.dtype.str}/{a.shape}".encode())
        h.update(np.ascontiguousarray(a).astype(a.dtype.newbyteorder("<"), copy=False).tobytes())
    return h.hexdigest()


def _checked_cells(arrays: dict[str, np.ndarray], N: int) -> tuple[np.ndarray, ...]:
    """The state arrays as a ``_set_cells`` tuple, after the checks every lookup of a query relies on
    (no index can leave its array, every bin starts at radius 0, breakpoints sorted within a bin)."""
    lcnt, cand, bp_r, bp_leaf, bin_off = (np.asarray(arrays[k]) for k in _STATE_ARRAYS)
    if any(a.ndim != 1 for a in (lcnt, cand, bp_r, bp_leaf, bin_off)):
        raise IndexStateError("margin index arrays must be one-dimensional")
    if not all(np.issubdtype(a.dtype, np.integer) for a in (lcnt, cand, bp_leaf, bin_off)):
        raise IndexStateError("margin index integer arrays have a non-integer dtype")
    lcnt, cand, bp_leaf, bin_off = (a.astype(np.int64) for a in (lcnt, cand, bp_leaf, bin_off))
    bp_r = bp_r.astype(np.float64)
    n_leaves, n_bp = len(lcnt), len(bp_r)
    problems = [
        (n_leaves == 0 or lcnt.min() < 1, "every leaf needs a candidate"),
        (int(lcnt.sum()) != len(cand), "candidate counts do not add up"),
        (len(cand) and (cand.min() < 0 or cand.max() >= N), "candidate segment out of range"),
        (len(bin_off) != N + 1 or bin_off[0] != 0 or bin_off[-1] != n_bp or np.any(np.diff(bin_off) < 1),
         "bin offsets inconsistent"),
        (len(bp_leaf) != n_bp or bp_leaf.min(initial=0) < 0 or bp_leaf.max(initial=0) >= n_leaves,
         "breakpoint leaf out of range"),
        (not np.all(np.isfinite(bp_r)), "non-finite breakpoint"),
    ]
    for bad, text in problems:
        if bad:
            raise IndexStateError(f"margin index is inconsistent: {text}")
    first = bin_off[:-1]
    inner = np.ones(n_bp, bool)
    inner[first] = False
    if np.any(bp_r[first] != 0.0) or np.any(np.diff(bp_r)[inner[1:]] < 0.0):
        raise IndexStateError("margin index is inconsistent: radial breakpoints")
    return lcnt, cand, bp_r, bp_leaf, bin_off


# ------------------------------------------------------------------------------- rejection reasons
#: the reason strings of :meth:`RejectionReasons.reason` (and :meth:`.artifact.StabilityDomain.classify`)
OUTSIDE_WORKSPACE = "outside_workspace"
TENSION_INFEASIBLE = "tension_infeasible"
INSIDE = "inside"


def outside_stable(kind: int) -> str:
    """``outside_stable:<fold|hopf|branch_point>`` for a stability-boundary kind code."""
    return f"outside_stable:{BoundaryKind(int(kind)).name.lower()}"


def edge_coefficients(winders: np.ndarray) -> np.ndarray:
    """(3, 3) rows (c_k, g_kx, g_ky) with edge_k(q) = c_k + g_k·q, the affine signed distances of
    :func:`~cdpr_stability.model.geometry.edge_distances` (evaluated once at 0, e_x, e_y)."""
    from ..model.geometry import edge_distances

    d = edge_distances(np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]), winders)   # (3 points, 3 edges)
    return np.stack([d[0], d[1] - d[0], d[2] - d[0]], axis=1)


def triangle_exit_radius(winders: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """r at which the ray r e(θ) from the centre leaves the winder triangle:
    min over the edges with g_k·e < 0 of c_k / (−g_k·e)  (edge_k(r e) = c_k + r g_k·e, c_k > 0 at the centre)."""
    c = edge_coefficients(winders)
    ge = np.cos(theta)[:, None] * c[None, :, 1] + np.sin(theta)[:, None] * c[None, :, 2]
    with np.errstate(divide="ignore"):
        r = np.where(ge < 0.0, c[None, :, 0] / np.where(ge < 0.0, -ge, 1.0), np.inf)
    return np.min(r, axis=1)


def scan_rejection_radii(cl, theta: np.ndarray, gamma_min: float, *, dr: float = 0.004, symmetry=None
                         ) -> tuple[np.ndarray, np.ndarray]:
    """(r_T^ray(θ), r_W^ray(θ)): the first radius along each ray where the equilibrium connected to the
    centre violates the tension (min_k Γ_k < Γ_min) or the workspace (its position leaves the triangle),
    inf if it does not before the branch ends or the ray leaves the triangle (r_cap = 1.001 × exit radius).

    Unlike the usable domain's r_T, r_W (capped at r_S, where only the first violation matters) these
    follow the branch past the stability boundary: they are what :class:`RejectionReasons` compares |q|
    with.  One :func:`.feasibility.scan_feasibility` (march + bisection, all rays batched); with the D3
    ``symmetry`` (:class:`.symmetry.Symmetry`, T and W are invariant) only the distinct images
    φ = (θ − α) mod 2π/3 folded onto [0, π/3] of the grid angles are scanned (~1/6 of them)."""
    from .feasibility import scan_feasibility

    theta = np.asarray(theta, dtype=float)
    if symmetry is not None:
        lo = symmetry.sector[0]
        phi = (theta - lo) % (2 * np.pi / 3)
        phi = np.where(phi > np.pi / 3, 2 * np.pi / 3 - phi, phi)
        reps, inverse = np.unique(np.round(phi, 12), return_inverse=True)
        r_t, r_w = scan_rejection_radii(cl, lo + reps, gamma_min, dr=dr)
        return r_t[inverse], r_w[inverse]
    scan = scan_feasibility(cl, theta, r_cap=1.001 * triangle_exit_radius(cl.winders, theta), dr=dr,
                            gamma_min=gamma_min)
    return scan.r_tension, scan.r_workspace


class RejectionReasons:
    """The reason a reference q outside the usable domain is refused, from precomputed radial data in
    O(log N) (one bisection in θ, a few float operations; no continuation, no ODE, no array):

        outside_workspace   if q is outside the winder triangle (exact: min_k edge_k(q) ≤ 0)
                            or |q| ≥ r_W^ray(θ_q)   (the equilibrium leaves the triangle before |q|);
        tension_infeasible  else if |q| > r_T^ray(θ_q)  (some Γ_k < Γ_min before |q|);
        outside_stable:<k>  otherwise, k the stability-boundary kind of the θ grid vertex nearest θ_q.

    r^ray(θ_q) between the grid vertices θ_i ≤ θ_q < θ_{i+1} is the chord of the polyline
    (θ_i, r_i) – (θ_{i+1}, r_{i+1}) (tested as for the usable boundary, by the side of the chord: no
    division); where only one of r_i, r_{i+1} is finite (the constraint starts being violated along the
    ray between them) the nearer vertex decides.  Corners of the usable domain are grid vertices, so a
    switch of the binding constraint is never interpolated across.

    Same precedence as the continuation reference the tests compare it with (tests/domain/outside_reference.py); they can differ only in the
    angular cell of a switch of a radial function, or where a violation is shorter than the reference's
    step (see tests/domain/test_classify_precomputed.py)."""

    def __init__(self, theta: np.ndarray, r_tension_ray: np.ndarray, r_workspace_ray: np.ndarray,
                 stable_kinds: np.ndarray, winders: np.ndarray) -> None:
        theta = np.asarray(theta, dtype=float)
        self.N = len(theta)
        self._theta = theta.tolist()
        self._t0 = float(theta[0])
        e = np.stack([np.cos(theta), np.sin(theta)], axis=1)
        self._chords = [self._chord_points(np.asarray(r, dtype=float), e)
                        for r in (r_workspace_ray, r_tension_ray)]
        names = {int(k): outside_stable(k) for k in np.unique(stable_kinds)}
        self._kind_names = [names[k] for k in np.asarray(stable_kinds).tolist()]
        self._edges = [tuple(row) for row in edge_coefficients(winders).tolist()]
        self._r_triangle = float(np.max(np.hypot(*np.asarray(winders, dtype=float).T)))

    @staticmethod
    def _chord_points(r: np.ndarray, e: np.ndarray) -> list[tuple[float, float] | None]:
        """Vertex points r_i e(θ_i) as Python floats, None where r_i is not finite (never violated)."""
        finite = np.isfinite(r)
        P = np.where(finite[:, None], np.where(finite, r, 0.0)[:, None] * e, 0.0).tolist()
        return [tuple(p) if f else None for p, f in zip(P, finite.tolist())]

    def reason(self, x: float, y: float) -> str:
        """Reason for the finite reference (x, y), assumed outside the usable domain (see the class)."""
        if not math.hypot(x, y) <= self._r_triangle:       # beyond every winder: outside the triangle
            return OUTSIDE_WORKSPACE
        for c, gx, gy in self._edges:
            if c + gx * x + gy * y <= 0.0:
                return OUTSIDE_WORKSPACE
        t = math.atan2(y, x)
        if t < self._t0:
            t += _TWO_PI
        i = bisect_right(self._theta, t) - 1
        if i < 0:
            i = self.N - 1
        j = i + 1 if i + 1 < self.N else 0
        ti, tj = self._theta[i], self._theta[j]
        di = (t - ti) % _TWO_PI
        nearer_i = di <= (tj - t) % _TWO_PI
        W, T = self._chords
        if self._beyond(W[i], W[j], nearer_i, x, y, True):
            return OUTSIDE_WORKSPACE
        if self._beyond(T[i], T[j], nearer_i, x, y, False):
            return TENSION_INFEASIBLE
        return self._kind_names[i if nearer_i else j]

    @staticmethod
    def _beyond(A, B, nearer_a: bool, x: float, y: float, on_counts: bool) -> bool:
        """q at or beyond the chord A–B seen from the centre (``on_counts``: on the chord counts too)."""
        if A is None or B is None:
            A = A if nearer_a else B
            if A is None:
                return False
            # one finite vertex: the ray's violation radius is taken as that vertex's (|q| vs |A|)
            over = x * x + y * y - (A[0] * A[0] + A[1] * A[1])
            return over >= 0.0 if on_counts else over > 0.0
        ex, ey = B[0] - A[0], B[1] - A[1]
        side = (ex * (y - A[1]) - ey * (x - A[0])) * (ex * (-A[1]) - ey * (-A[0]))
        return side <= 0.0 if on_counts else side < 0.0
