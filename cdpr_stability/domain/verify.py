"""Verification of a cached domain before it is trusted: a cache entry is only data on disk, so it is
checked against the model of the REQUESTED configuration, not against what the file says about itself.

1. Bounded reading (:func:`read_npz_bounded`): the zip members' sizes and every array's ``.npy`` header
   (dtype, shape) are checked before any array is read, so a huge or hostile file costs no memory.
2. Identity (:func:`check_identity`): the stored inputs equal the canonical inputs of the request, and
   sha256(stored inputs) equals the stored domain_id and the file name.
3. Structure (:func:`check_structure`): one θ grid (strictly increasing in [−π, π)), finite radii ≥ 0,
   r = min(r_S, r_T, r_W) (to 1e-5 relative: at a corner r is the solved corner, r_S the polyline's chord
   there), valid kind codes, consistent shapes.
4. Physics (:func:`spot_check`, ~10-20 ms): at a random sample of boundary vertices (``n_vertices``, one per
   angular sector, every kind present) the equilibrium connected to the centre is computed (homotopy from the
   centre, batched Newton: :func:`.certify.connected_equilibria`) just inside, at r(1 − ε), and just outside,
   at r(1 + ε) (Newton from the inside equilibrium, same branch = same sign of det ∂f/∂x as at the centre):

   - inside: on the branch, max Re λ < 0, min_k Γ_k ≥ Γ_min, position strictly inside the triangle;
   - outside, by the vertex's kind: FOLD / BRANCH_POINT: the branch is lost, or its max-Re eigenvalue is
     real and > 0; HOPF: on the branch with a complex pair, Re > 0; TENSION: on the branch with
     min_k Γ_k < Γ_min; WORKSPACE: on the branch with its position outside the triangle, or the
     reference itself outside it (what :class:`.margin.RejectionReasons` refuses as outside_workspace);

   and at ``n_interior`` random interior points (a fraction 0.05-0.9 of r_U) stable and feasible.

   ε = 1e-3 (relative): the stored vertices are accurate to ~1e-9 relative (continuation and bisection
   tolerances) and at |Δr| = 1e-3 r the crossing eigenvalue (∝ Δr at a Hopf/BP, ∝ √Δr at a fold) and the
   tension / edge margins (∝ Δr) are orders of magnitude above rounding, so a correct entry never fails;
   while |Δr| ≤ 1e-3 × 0.6 m = 0.6 mm is far below the gate's safety margin (0.01 m), so an entry that
   passes is that close to the model at every sampled vertex.  Samples are drawn afresh at each load, so
   a tampered subset of vertices cannot be placed where the check never looks.

Any failure raises :class:`CacheVerificationError` with what failed (the caller logs it and recomputes).
"""

from __future__ import annotations

import json
import math
import time
import zipfile
from dataclasses import dataclass

import numpy as np

from ..model import ClosedLoop
from ..model.geometry import edge_distances
from ._batch import batch_max_real, batch_newton, newton_jacobian
from .certify import RETRY_STEPS, connected_equilibria
from .kinds import BoundaryKind, ray_direction

#: relative offset of the just-inside / just-outside points (see the module docstring)
REL_EPS = 1e-3
#: the largest array (elements) and zip member (bytes) an entry may hold; a real entry has ~1e3-1e5
MAX_ELEMENTS = 4_000_000
MAX_MEMBER_BYTES = 64 * 2**20
#: homotopy steps from the centre to the sample points (batched Newton with a secant predictor)
HOMOTOPY_STEPS = 6
_STABILITY = (int(BoundaryKind.FOLD), int(BoundaryKind.HOPF), int(BoundaryKind.BRANCH_POINT))
_ALL_KINDS = _STABILITY + (int(BoundaryKind.TENSION), int(BoundaryKind.WORKSPACE))


class CacheVerificationError(ValueError):
    """A cache entry that does not check out (unreadable, oversized, another configuration, inconsistent,
    or contradicting the model); the message says what failed."""


@dataclass(frozen=True)
class SpotCheck:
    """What :func:`spot_check` checked and how long it took."""

    n_vertices: int
    n_interior: int
    kinds: tuple[str, ...]
    seconds: float

    def __str__(self) -> str:
        return (f"verified ({self.n_vertices} vertices [{', '.join(self.kinds)}], {self.n_interior} interior "
                f"points, {1e3 * self.seconds:.0f} ms)")


# ------------------------------------------------------------------------------------ bounded reading
def read_npz_bounded(path, *, max_elements: int = MAX_ELEMENTS, max_member_bytes: int = MAX_MEMBER_BYTES
                     ) -> dict[str, np.ndarray]:
    """All arrays of an ``.npz`` file, refusing it (:class:`CacheVerificationError`) before reading any
    array if a member is larger than ``max_member_bytes`` uncompressed, an array header is not a plain
    numeric / string dtype, or an array has more than ``max_elements`` elements.  No pickle."""
    try:
        with zipfile.ZipFile(path) as zf:
            for info in zf.infolist():
                if info.file_size > max_member_bytes:
                    raise CacheVerificationError(f"member {info.filename} holds {info.file_size} bytes "
                                                 f"(limit {max_member_bytes})")
                with zf.open(info) as f:
                    shape, dtype = _npy_header(f)
                if dtype.hasobject or dtype.kind not in "biufU":
                    raise CacheVerificationError(f"array {info.filename} has dtype {dtype}")
                if math.prod(shape) > max_elements:
                    raise CacheVerificationError(f"array {info.filename} has shape {shape} "
                                                 f"(limit {max_elements} elements)")
        with np.load(path, allow_pickle=False) as z:
            return {k: z[k] for k in z.files}
    except CacheVerificationError:
        raise
    except Exception as error:      # truncated, not a zip, bad header, ...
        raise CacheVerificationError(f"unreadable ({type(error).__name__}: {error})") from error


def _npy_header(f) -> tuple[tuple[int, ...], np.dtype]:
    version = np.lib.format.read_magic(f)
    reader = {(1, 0): np.lib.format.read_array_header_1_0, (2, 0): np.lib.format.read_array_header_2_0}
    if version not in reader:
        raise CacheVerificationError(f"npy format {version}")
    shape, _fortran, dtype = reader[version](f)
    return tuple(int(n) for n in shape), np.dtype(dtype)


# ------------------------------------------------------------------------------------ identity, structure
def check_identity(meta: dict, expected_inputs: dict | None, file_id: str | None, hash_of) -> None:
    """Stored inputs == the request's canonical inputs; hash_of(stored inputs) == stored domain_id ==
    ``file_id`` (the file name), whichever of the expectations are given."""
    inputs, stored_id = meta.get("inputs"), meta.get("domain_id")
    if not isinstance(inputs, dict) or not isinstance(stored_id, str):
        raise CacheVerificationError("no inputs / domain_id in the metadata")
    if expected_inputs is not None and _canonical(inputs) != _canonical(expected_inputs):
        diff = sorted(k for k in set(inputs) | set(expected_inputs) if inputs.get(k) != expected_inputs.get(k))
        raise CacheVerificationError(f"it holds domain {stored_id} of other inputs (differing: {', '.join(diff)})")
    if hash_of(inputs) != stored_id:
        raise CacheVerificationError(f"its domain_id {stored_id} is not the hash of its inputs")
    if file_id is not None and stored_id != file_id:
        raise CacheVerificationError(f"it holds domain {stored_id}, its name says {file_id}")


def _canonical(d: dict) -> str:
    return json.dumps(d, sort_keys=True, separators=(",", ":"))


def check_structure(arrays: dict[str, np.ndarray], radial: tuple[str, ...], polyline: tuple[str, ...]) -> None:
    """Shapes and values every query relies on: the ``radial`` arrays (N,) on one θ grid strictly increasing
    in [−π, π), r finite > 0 and = min(r_S, r_T, r_W), kind codes valid (stable_kinds stability kinds),
    the ``polyline`` arrays (M, 2) / (M,)."""
    missing = [k for k in radial + polyline if k not in arrays]
    if missing:
        raise CacheVerificationError(f"arrays missing: {', '.join(missing)}")
    N = arrays["theta"].shape[0] if arrays["theta"].ndim == 1 else -1
    for k in radial:
        if arrays[k].shape != (N,) or N < 3:
            raise CacheVerificationError(f"array {k} has shape {arrays[k].shape}, the θ grid {N}")
    theta, r, kinds, sk = (arrays[k] for k in ("theta", "r", "kinds", "stable_kinds"))
    problems = [
        (not np.issubdtype(kinds.dtype, np.integer) or not np.issubdtype(sk.dtype, np.integer), "kind dtypes"),
        (not np.all(np.isfinite(theta)) or theta[0] < -np.pi or theta[-1] >= np.pi or np.any(np.diff(theta) <= 0),
         "θ grid not strictly increasing in [-π, π)"),
        (not np.all(np.isfinite(r)) or np.any(r < 0), "radii not finite and ≥ 0"),
        (not np.all(np.isin(kinds, _ALL_KINDS)) or not np.all(np.isin(sk, _STABILITY)), "invalid kind codes"),
    ]
    for bad, text in problems:
        if bad:
            raise CacheVerificationError(f"inconsistent: {text}")
    with np.errstate(invalid="ignore"):
        r_min = np.min(np.stack([arrays["r_stable"], arrays["r_tension"], arrays["r_workspace"]]), axis=0)
        if not np.all(np.abs(r - r_min) <= 1e-5 * r):     # at a corner r is the solved corner, r_S the chord's
            raise CacheVerificationError("inconsistent: r is not min(r_stable, r_tension, r_workspace)")
    q_ref, q_eq, vk = (arrays[k] for k in polyline)
    if q_ref.ndim != 2 or q_ref.shape[1:] != (2,) or q_eq.shape != q_ref.shape or vk.shape != q_ref.shape[:1]:
        raise CacheVerificationError("inconsistent: stability polyline shapes")


# ------------------------------------------------------------------------------------ physics
def spot_check(cl: ClosedLoop, gamma_min: float, theta: np.ndarray, r: np.ndarray, kinds: np.ndarray,
               r_stable: np.ndarray, *, n_vertices: int = 24, n_interior: int = 32, rel_eps: float = REL_EPS,
               rng: np.random.Generator | None = None) -> SpotCheck:
    """The physical check of the module docstring on a random sample; raises :class:`CacheVerificationError`
    naming the first failing vertex (index, kind, angle, radius, what failed).

    Two refinements: a TENSION / WORKSPACE vertex whose stability radius r_S is within ε of it may have
    lost the branch just outside (the fold is that close: the boundary is still right to 2ε r, and the
    inside check holds the branch up to r(1 − ε)); a vertex at r ≈ 0 (an empty domain: the constraint is
    violated at the centre already; r ≤ 1e-8 × the triangle's size) has only its outside check, at the
    centre."""
    t0 = time.perf_counter()
    rng = np.random.default_rng() if rng is None else rng
    kinds = np.asarray(kinds, dtype=np.int64)
    idx = sample_vertices(kinds, theta, n_vertices, rng)
    e = ray_direction(theta[idx])
    Q_in, Q_out = (r[idx] * (1 - rel_eps))[:, None] * e, (r[idx] * (1 + rel_eps))[:, None] * e
    tiny = 1e-8 * float(np.max(np.hypot(*np.asarray(cl.winders, dtype=float).T)))
    nonzero = np.flatnonzero(r > tiny)
    j = rng.choice(nonzero, n_interior) if nonzero.size else np.zeros(0, dtype=np.int64)
    Q_int = (r[j] * rng.uniform(0.05, 0.9, len(j)))[:, None] * ray_direction(theta[j])
    # inside and interior points: homotopy from the centre; outside: a short Newton step from inside
    Q = np.vstack([Q_in, Q_int])
    X, on = _on_branch(cl, *connected_equilibria(cl, Q, n_steps=HOMOTOPY_STEPS), Q)
    ok = _feasible_stable(cl, gamma_min, X, Q, on)
    if not ok.all():
        # near a winder the equilibrium moves much faster than the reference (dq/dq_r ≫ 1) and the short
        # homotopy jumps: a finer one from the centre decides before the entry is called wrong
        b = np.flatnonzero(~ok)
        Xb, onb = _on_branch(cl, *connected_equilibria(cl, Q[b], n_steps=RETRY_STEPS), Q[b])
        X[b], on[b] = Xb, onb
        ok[b] = _feasible_stable(cl, gamma_min, Xb, Q[b], onb)
    n = len(idx)
    bad = np.flatnonzero(~ok[:n] & (r[idx] > tiny))
    if bad.size:
        raise CacheVerificationError(_where(idx[bad[0]], kinds, theta, r, "just inside it is not stable and feasible"))
    bad = np.flatnonzero(~ok[n:])
    if bad.size:
        q = Q_int[bad[0]]
        raise CacheVerificationError(f"interior point ({q[0]:+.4f}, {q[1]:+.4f}) is not stable and feasible")
    X_out, conv = batch_newton(cl, X[:n], Q_out, max_step=10 * rel_eps * float(np.max(r)))
    X_out, on_out = _on_branch(cl, X_out, conv, Q_out)
    fold_near = np.asarray(r_stable)[idx] <= r[idx] * (1 + rel_eps)
    bad = np.flatnonzero(~_violated(cl, gamma_min, kinds[idx], X_out, Q_out, on_out, fold_near))
    if bad.size:
        raise CacheVerificationError(_where(idx[bad[0]], kinds, theta, r,
                                            "just outside it its constraint is not violated"))
    names = tuple(BoundaryKind(k).name.lower() for k in sorted(set(kinds[idx].tolist())))
    return SpotCheck(n, len(j), names, time.perf_counter() - t0)


#: vertices closer than this [rad] to a switch of the boundary kind (a corner, a BP at a cusp tip) are
#: sampled only for a kind found nowhere else: at a cusp the branch connected to the centre is hard to
#: follow just inside (three equilibria within ~1e-5 m), which is no fault of the domain
SWITCH_BAND = 0.01


def sample_vertices(kinds: np.ndarray, theta: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    """n vertex indices: one vertex of every kind present, the rest one per equal angular sector, all drawn
    at random, preferring vertices farther than :data:`SWITCH_BAND` from a switch of the kind."""
    switch = theta[(kinds != np.roll(kinds, 1)) | (kinds != np.roll(kinds, -1))]
    if switch.size:
        gap = np.abs((theta[:, None] - switch[None, :] + np.pi) % (2 * np.pi) - np.pi)
        near_switch = np.min(gap, axis=1) < SWITCH_BAND
    else:
        near_switch = np.zeros(len(kinds), dtype=bool)

    def draw(among: np.ndarray) -> None:
        cand = np.flatnonzero(among & ~near_switch)
        cand = cand if cand.size else np.flatnonzero(among)
        if cand.size:
            pick.append(int(rng.choice(cand)))

    pick: list[int] = []
    for k in np.unique(kinds).tolist():
        draw(kinds == k)
    n_sectors = max(n - len(pick), 0)
    sector = np.floor((theta + np.pi) / (2 * np.pi) * max(n_sectors, 1)).astype(np.int64)
    for s in range(n_sectors):
        draw(sector == s)
    return np.array(pick, dtype=np.int64)


def _on_branch(cl: ClosedLoop, X: np.ndarray, ok: np.ndarray, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(X, ok & on the centre's branch): the sign of det ∂f/∂x is that at the centre (it flips at the fold
    where the connected branch ends and is opposite on the sibling branch)."""
    sign0 = np.sign(np.linalg.det(cl.jacobian_state(np.zeros(cl.n_states), np.zeros(2))))
    ok = np.array(ok, dtype=bool)
    if ok.any():
        ok[ok] &= np.sign(np.linalg.det(newton_jacobian(cl, X[ok], Q[ok]))) == sign0
    return X, ok


def _feasible_stable(cl, gamma_min, X, Q, on) -> np.ndarray:
    re, _ = batch_max_real(cl, X, Q)
    return (on & (re < 0.0) & (np.min(cl.winding_torques(X, Q), axis=1) >= gamma_min)
            & (np.min(edge_distances(X[:, :2], cl.winders), axis=1) > 0.0))


def _violated(cl, gamma_min, kinds, X, Q, on, fold_near) -> np.ndarray:
    """Whether each outside point violates the constraint of its vertex's kind (module docstring);
    ``fold_near``: a lost branch also counts for TENSION / WORKSPACE (see :func:`spot_check`)."""
    re, im = batch_max_real(cl, X, Q)
    unstable_real = ~on | ((re > 0.0) & (im <= 1e-9))
    hopf = on & (re > 0.0) & (im > 1e-9)
    lost_at_fold = ~on & fold_near
    tension = (on & (np.min(cl.winding_torques(X, Q), axis=1) < gamma_min)) | lost_at_fold
    # the reference itself outside the triangle is refused as outside_workspace (the ray-built domain
    # ends at the triangle where the PD's static error keeps the equilibrium inside)
    workspace = ((on & (np.min(edge_distances(X[:, :2], cl.winders), axis=1) <= 0.0)) | lost_at_fold
                 | (np.min(edge_distances(Q, cl.winders), axis=1) <= 0.0))
    by_kind = {BoundaryKind.FOLD: unstable_real, BoundaryKind.BRANCH_POINT: unstable_real, BoundaryKind.HOPF: hopf,
               BoundaryKind.TENSION: tension, BoundaryKind.WORKSPACE: workspace}
    out = np.zeros(len(kinds), dtype=bool)
    for k, v in by_kind.items():
        out[kinds == k] = v[kinds == k]
    return out


def _where(i: int, kinds, theta, r, what: str) -> str:
    return (f"boundary vertex {int(i)} ({BoundaryKind(int(kinds[i])).name}, θ = {math.degrees(float(theta[i])):+.2f}°, "
            f"r = {float(r[i]):.5f} m): {what}")
