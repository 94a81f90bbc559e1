"""Typed results: :class:`Branch` of :class:`BranchPoint` with a list of :class:`SpecialPoint`.

A branch is the output of one continuation run (an equilibrium curve in one free parameter, or a
fold / Hopf curve in two).  ``Branch.points`` are in curve order; located special points are also
inserted as ordinary points (so plots go through them), and ``SpecialPoint.index`` is the index of
that point in ``Branch.points``.  Serialisable to JSON (:meth:`Branch.to_json`) and to ``.npz``
(:meth:`Branch.save_npz`); the round trip preserves all arrays to full precision.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from enum import Enum
from typing import Any, Iterator

import numpy as np


class PointKind(str, Enum):
    """Kinds of special points (MatCont labels)."""

    LP = "LP"   # limit point (fold) of equilibria
    H = "H"     # Andronov-Hopf
    BP = "BP"   # branch point
    CP = "CP"   # cusp (fold curve, a = 0)
    BT = "BT"   # Bogdanov-Takens
    ZH = "ZH"   # zero-Hopf (fold-Hopf)
    HH = "HH"   # double Hopf
    GH = "GH"   # generalised Hopf (Bautin, l1 = 0)
    LPC = "LPC"  # fold (limit point) of limit cycles
    PD = "PD"   # period doubling of limit cycles (a Floquet multiplier -1)
    NS = "NS"   # Neimark-Sacker (torus) bifurcation of limit cycles (a complex multiplier pair on |mu| = 1)
    UZ = "UZ"   # zero of a user function (settings.user_functions; data['function'] names it)
    EP = "EP"   # end point of a branch


class TerminationReason(str, Enum):
    """Why a continuation run ended (``Branch.termination``)."""

    MAX_POINTS = "max_points"            # settings.max_points reached
    BOUNDARY = "parameter_bound"         # a free parameter hit settings.bounds (EP located on it)
    CLOSED = "closed_curve"              # the curve returned to its start point
    STEP_TOO_SMALL = "step_too_small"    # corrector failures drove the step below min_step
    STOPPED = "stopped"                  # the caller closed the generator
    SINGULAR = "singular"                # a tangent could not be computed (degenerate curve)
    TIME_LIMIT = "time_limit"            # settings.max_time_s exceeded
    SPECIAL_POINT = "special_point"      # a special point of a kind in settings.stop_at was located


def _c(a) -> np.ndarray:
    return np.asarray(a)


@dataclass(slots=True)
class BranchPoint:
    """One point on a curve.

    ``x``: state, ``p``: full parameter vector, ``eigenvalues`` of f_x (complex), ``n_unstable``:
    number of eigenvalues with positive real part, ``s``: arclength from the start of the run,
    ``label``: special-point label or ``None``, ``data``: extra scalars (e.g. ``omega``, ``kappa``).
    """

    x: np.ndarray
    p: np.ndarray
    eigenvalues: np.ndarray
    n_unstable: int
    s: float = 0.0
    label: str | None = None
    data: dict[str, float] = field(default_factory=dict)

    @property
    def stable(self) -> bool:
        return self.n_unstable == 0


@dataclass
class SpecialPoint:
    """A located special point: ``kind``, index into ``Branch.points``, location and ``data``.

    ``data`` holds the kind-specific quantities, e.g. ``omega`` and ``l1`` for H (l1 < 0:
    supercritical), ``a`` for LP (fold coefficient), ``omega1``/``omega2`` for HH, ...
    """

    kind: PointKind
    index: int
    x: np.ndarray
    p: np.ndarray
    eigenvalues: np.ndarray
    data: dict[str, Any] = field(default_factory=dict)
    message: str = ""

    def __repr__(self) -> str:
        d = ", ".join(f"{k}={v:.6g}" if isinstance(v, (float, int)) else f"{k}={v}" for k, v in self.data.items()
                      if not isinstance(v, (list, np.ndarray)))
        return f"SpecialPoint({self.kind.value}, index={self.index}, p={np.array2string(self.p, precision=8)}, {d})"


@dataclass
class Branch:
    """A computed curve: points, special points, free parameters and termination information."""

    kind: str                      # 'EQ', 'LP' (fold curve), 'H' (Hopf curve)
    free: tuple[str, ...]
    param_names: tuple[str, ...]
    points: list[BranchPoint] = field(default_factory=list)
    special_points: list[SpecialPoint] = field(default_factory=list)
    termination: TerminationReason | None = None
    message: str = ""
    closed: bool = False

    # ---------------------------------------------------------------- access
    def __len__(self) -> int:
        return len(self.points)

    def __iter__(self) -> Iterator[BranchPoint]:
        return iter(self.points)

    def __getitem__(self, i):
        return self.points[i]

    @property
    def x(self) -> np.ndarray:
        """States, shape (npoints, n)."""
        return np.array([pt.x for pt in self.points])

    @property
    def p(self) -> np.ndarray:
        """Full parameter vectors, shape (npoints, nparams)."""
        return np.array([pt.p for pt in self.points])

    def param(self, name: str) -> np.ndarray:
        """Values of parameter ``name`` along the branch."""
        return self.p[:, self.param_names.index(name)]

    @property
    def n_unstable(self) -> np.ndarray:
        return np.array([pt.n_unstable for pt in self.points], dtype=int)

    @property
    def eigenvalues(self) -> np.ndarray:
        return np.array([pt.eigenvalues for pt in self.points])

    def special(self, kind: str | PointKind) -> list[SpecialPoint]:
        """Special points of the given kind (``branch.special('H')``)."""
        k = PointKind(kind)
        return [sp for sp in self.special_points if sp.kind == k]

    # ----------------------------------------------------------- serialisation
    def to_dict(self) -> dict[str, Any]:
        def cplx(a):
            a = np.asarray(a, dtype=complex)
            return {"re": a.real.tolist(), "im": a.imag.tolist()}

        def clean(d):
            out = {}
            for k, v in d.items():
                if isinstance(v, np.ndarray):
                    v = cplx(v) if np.iscomplexobj(v) else v.tolist()
                elif isinstance(v, (complex, np.complexfloating)):
                    v = {"re": float(np.real(v)), "im": float(np.imag(v))}
                elif isinstance(v, np.generic):
                    v = v.item()
                out[k] = v
            return out

        return {
            "kind": self.kind, "free": list(self.free), "param_names": list(self.param_names),
            "termination": None if self.termination is None else self.termination.value,
            "message": self.message, "closed": self.closed,
            "points": [{"x": pt.x.tolist(), "p": pt.p.tolist(), "eigenvalues": cplx(pt.eigenvalues),
                        "n_unstable": int(pt.n_unstable), "s": float(pt.s), "label": pt.label,
                        "data": clean(pt.data)} for pt in self.points],
            "special_points": [{"kind": sp.kind.value, "index": sp.index, "x": sp.x.tolist(), "p": sp.p.tolist(),
                                "eigenvalues": cplx(sp.eigenvalues), "data": clean(sp.data),
                                "message": sp.message} for sp in self.special_points],
        }

    def to_json(self, path: str | None = None, **kw) -> str:
        """JSON text of the branch (floats with full precision); also written to ``path`` if given."""
        txt = json.dumps(self.to_dict(), **kw)
        if path is not None:
            with open(path, "w") as fh:
                fh.write(txt)
        return txt

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> "Branch":
        def cplx(c):
            return np.asarray(c["re"], dtype=float) + 1j * np.asarray(c["im"], dtype=float)

        def unclean(dd):
            return {k: (complex(v["re"], v["im"]) if isinstance(v, dict) and set(v) == {"re", "im"}
                        and not isinstance(v["re"], list) else
                        (cplx(v) if isinstance(v, dict) and set(v) == {"re", "im"} else v))
                    for k, v in dd.items()}

        b = cls(kind=d["kind"], free=tuple(d["free"]), param_names=tuple(d["param_names"]),
                termination=None if d["termination"] is None else TerminationReason(d["termination"]),
                message=d.get("message", ""), closed=bool(d.get("closed", False)))
        b.points = [BranchPoint(x=np.asarray(q["x"], float), p=np.asarray(q["p"], float),
                                eigenvalues=cplx(q["eigenvalues"]), n_unstable=int(q["n_unstable"]),
                                s=float(q["s"]), label=q["label"], data=unclean(q["data"])) for q in d["points"]]
        b.special_points = [SpecialPoint(kind=PointKind(q["kind"]), index=int(q["index"]),
                                         x=np.asarray(q["x"], float), p=np.asarray(q["p"], float),
                                         eigenvalues=cplx(q["eigenvalues"]), data=unclean(q["data"]),
                                         message=q.get("message", "")) for q in d["special_points"]]
        return b

    @classmethod
    def from_json(cls, text_or_path: str) -> "Branch":
        """Inverse of :meth:`to_json` (accepts the JSON text or a file path)."""
        s = text_or_path.lstrip()
        if not s.startswith("{"):
            with open(text_or_path) as fh:
                s = fh.read()
        return cls.from_dict(json.loads(s))

    def save_npz(self, path) -> None:
        """Arrays (x, p, eigenvalues, n_unstable, s) as npz arrays, everything else as embedded JSON."""
        n = len(self.points)
        neig = max((len(pt.eigenvalues) for pt in self.points), default=0)
        eig = np.full((n, neig), np.nan + 0j)
        for i, pt in enumerate(self.points):
            eig[i, : len(pt.eigenvalues)] = pt.eigenvalues
        meta = self.to_dict()
        for q in meta["points"]:   # the bulk arrays go binary, the rest stays JSON
            del q["x"], q["p"], q["eigenvalues"]
        np.savez(path, x=self.x if n else np.zeros((0, 0)), p=self.p if n else np.zeros((0, 0)), eigenvalues=eig,
                 meta=np.array(json.dumps(meta)))

    @classmethod
    def load_npz(cls, path) -> "Branch":
        """Inverse of :meth:`save_npz`."""
        with np.load(path, allow_pickle=False) as z:
            meta = json.loads(str(z["meta"]))
            x, p, eig = z["x"], z["p"], z["eigenvalues"]
        for i, q in enumerate(meta["points"]):
            e = eig[i]
            e = e[~np.isnan(e.real)]
            q["x"], q["p"], q["eigenvalues"] = x[i].tolist(), p[i].tolist(), {"re": e.real.tolist(), "im": e.imag.tolist()}
        return cls.from_dict(meta)
