"""Typed results: :class:`Branch` of :class:`BranchPoint` with a list of :class:`SpecialPoint`.

A branch is the output of one continuation run (an equilibrium curve in one free parameter, or a
fold / Hopf curve in two).  ``Branch.points`` are in curve order; located special points are also
inserted as ordinary points (so plots go through them), and ``SpecialPoint.index`` is the index of
that point in ``Branch.points``.  Serialisable to JSON (:meth:`Branch.to_json`); exported to ``.npz``
(:meth:`Branch.to_npz`, exact) and CSV (:meth:`Branch.to_csv`, repr-precision floats), read back by
:meth:`Branch.from_npz`, :meth:`Branch.from_csv` or :func:`read_export`.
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

    # ------------------------------------------------------------------ export
    def _eigen_name(self) -> str:
        """``'multiplier'`` on limit-cycle branches (their ``eigenvalues`` are the Floquet multipliers),
        else ``'eigenvalue'``: the column / array prefix of the exports."""
        return "multiplier" if self.kind == "LC" else "eigenvalue"

    def to_npz(self, path) -> None:
        """Export the branch to ``path`` (``.npz``), exactly: :meth:`from_npz` / :func:`read_export` give
        back an equal branch (every float bit for bit, data of every type).

        Arrays, one row per point (``npts`` points, ``n`` states, ``m`` eigenvalues at most):
        ``x`` (npts, n), ``p`` (npts, nparams) with ``param_names`` (str), ``eigenvalues`` (npts, m,
        complex, NaN-padded: the Floquet multipliers on a limit-cycle branch, ``eigen_kind`` says which),
        ``n_unstable`` (int), ``stable`` (bool: no eigenvalue with Re > 0 / no multiplier outside the unit
        circle besides the trivial one), ``s`` (arclength), ``label`` (str, '' for none); the special
        points ``special_kind`` (str), ``special_index`` (into the point rows), ``special_x``,
        ``special_p``; and ``meta``: everything (every point's and special point's ``data`` included,
        e.g. ``period``, ``l1``, a cycle's ``profile``) as JSON text with full-precision floats.
        Plain numpy reads it: ``np.load(path)['x']``."""
        n = len(self.points)
        neig = max((len(pt.eigenvalues) for pt in self.points), default=0)
        eig = np.full((n, neig), np.nan + 0j)
        for i, pt in enumerate(self.points):
            eig[i, : len(pt.eigenvalues)] = pt.eigenvalues
        meta = self.to_dict()
        for q in meta["points"]:   # the bulk arrays go binary, the rest stays JSON
            del q["x"], q["p"], q["eigenvalues"]
        sps = self.special_points
        np.savez(path, x=self.x if n else np.zeros((0, 0)), p=self.p if n else np.zeros((0, 0)), eigenvalues=eig,
                 param_names=np.array(self.param_names, dtype=str), eigen_kind=np.array(self._eigen_name()),
                 n_unstable=self.n_unstable, stable=self.n_unstable == 0,
                 s=np.array([pt.s for pt in self.points], dtype=float),
                 label=np.array([pt.label or "" for pt in self.points], dtype=str),
                 special_kind=np.array([sp.kind.value for sp in sps], dtype=str),
                 special_index=np.array([sp.index for sp in sps], dtype=int),
                 special_x=np.array([sp.x for sp in sps]) if sps else np.zeros((0, 0)),
                 special_p=np.array([sp.p for sp in sps]) if sps else np.zeros((0, 0)),
                 meta=np.array(json.dumps(meta)))

    save_npz = to_npz

    @classmethod
    def from_npz(cls, path) -> "Branch":
        """Inverse of :meth:`to_npz` (the branch itself: ``meta`` and the binary ``x``, ``p``,
        ``eigenvalues``)."""
        with np.load(path, allow_pickle=False) as z:
            meta = json.loads(str(z["meta"]))
            x, p, eig = z["x"], z["p"], z["eigenvalues"]
        for i, q in enumerate(meta["points"]):
            e = eig[i]
            e = e[~np.isnan(e.real)]
            q["x"], q["p"], q["eigenvalues"] = x[i].tolist(), p[i].tolist(), {"re": e.real.tolist(), "im": e.imag.tolist()}
        return cls.from_dict(meta)

    load_npz = from_npz

    def to_csv(self, path) -> None:
        """Export the branch to ``path`` as CSV text (UTF-8), every float written with ``repr`` (the
        shortest string that reads back to the same double: :meth:`from_csv` returns the values bit for
        bit).

        Layout: one ``#`` line first (``# cdpr_stability branch {JSON}``: kind, free, param_names,
        termination, closed, message, n_states, n_eigen), then the **points** table, a blank line, the **special points** table.  Points: ``index, s,
        label, n_unstable, stable``, one column per parameter (by name), ``x0 .. x{n-1}``, then
        ``eigenvalue{k}_re, eigenvalue{k}_im`` (``multiplier{k}_...``: the Floquet multipliers on a
        limit-cycle branch; empty where a point has fewer), then one column per scalar ``data`` key
        met on any point (e.g. ``period``, ``amplitude``, ``omega``; empty where absent).  Special
        points: ``kind, index`` (its row in the points table), the parameters, ``x..``, the
        eigenvalues, ``message``, then ``data`` as one JSON object (all its data: scalars, complex
        numbers as ``{"re", "im"}``, arrays as lists).  Array-valued point data (a cycle's ``profile``,
        ``mesh``) are not in the CSV: use :meth:`to_npz` for those."""
        import csv

        r = repr
        names = self._eigen_name()
        n = max((pt.x.size for pt in self.points), default=0)
        neig = max((len(pt.eigenvalues) for pt in self.points + self.special_points), default=0)
        keys: list[str] = []
        for pt in self.points:
            for k, v in pt.data.items():
                if k not in keys and _scalar(v):
                    keys.append(k)

        def eig_cells(e):
            out = []
            for k in range(neig):
                out += [r(float(e[k].real)), r(float(e[k].imag))] if k < len(e) else ["", ""]
            return out
        eig_cols = [f"{names}{k}_{part}" for k in range(neig) for part in ("re", "im")]
        with open(path, "w", newline="", encoding="utf-8") as fh:
            head = {"kind": self.kind, "free": list(self.free), "param_names": list(self.param_names),
                    "termination": None if self.termination is None else self.termination.value,
                    "closed": self.closed, "message": self.message, "n_states": n, "n_eigen": neig,
                    "eigen": names}
            fh.write("# cdpr_stability branch " + json.dumps(head) + "\n")
            w = csv.writer(fh, lineterminator="\n")
            w.writerow(["index", "s", "label", "n_unstable", "stable", *self.param_names,
                        *[f"x{j}" for j in range(n)], *eig_cols, *keys])
            for i, pt in enumerate(self.points):
                w.writerow([i, r(float(pt.s)), pt.label or "", int(pt.n_unstable), int(pt.n_unstable == 0),
                            *[r(float(v)) for v in pt.p], *[r(float(v)) for v in pt.x], *eig_cells(pt.eigenvalues),
                            *[_cell(pt.data[k]) if k in pt.data else "" for k in keys]])
            fh.write("\n")
            w.writerow(["kind", "index", *self.param_names, *[f"x{j}" for j in range(n)], *eig_cols, "message",
                        "data"])
            d = self.to_dict()["special_points"]
            for sp, sd in zip(self.special_points, d):
                w.writerow([sp.kind.value, int(sp.index), *[r(float(v)) for v in sp.p], *[r(float(v)) for v in sp.x],
                            *eig_cells(sp.eigenvalues), sp.message, json.dumps(sd["data"])])

    @classmethod
    def from_csv(cls, path) -> "Branch":
        """Inverse of :meth:`to_csv`: the branch with every exported value (array-valued point data,
        which the CSV does not hold, are absent)."""
        import csv

        with open(path, newline="", encoding="utf-8") as fh:
            head = json.loads(fh.readline()[len("# cdpr_stability branch "):])
            rows = list(csv.reader(fh))       # (quoted fields may hold newlines)
        blank = rows.index([])
        pts_rows, sp_rows = rows[:blank], rows[blank + 1:]
        free, names = tuple(head["free"]), tuple(head["param_names"])
        b = cls(kind=head["kind"], free=free, param_names=names, message=head["message"],
                closed=bool(head["closed"]),
                termination=None if head["termination"] is None else TerminationReason(head["termination"]))
        np_, n, neig = len(names), int(head["n_states"]), int(head["n_eigen"])
        e0 = 5 + np_ + n
        keys = pts_rows[0][e0 + 2 * neig:]

        def eig(cells):
            return np.array([complex(float(cells[2 * k]), float(cells[2 * k + 1])) for k in range(neig)
                             if cells[2 * k] != ""], dtype=complex)
        for row in pts_rows[1:]:
            data = {k: _uncell(v) for k, v in zip(keys, row[e0 + 2 * neig:]) if v != ""}
            b.points.append(BranchPoint(x=np.array([float(v) for v in row[5 + np_: e0]]),
                                        p=np.array([float(v) for v in row[5: 5 + np_]]),
                                        eigenvalues=eig(row[e0: e0 + 2 * neig]), n_unstable=int(row[3]),
                                        s=float(row[1]), label=row[2] or None, data=data))
        tmp = {"kind": b.kind, "free": list(free), "param_names": list(names), "termination": None, "points": [],
               "special_points": []}     # from_dict's reading of a special point's data (complex, arrays)
        for row in sp_rows[1:]:
            e1 = 2 + np_ + n
            sd = {"kind": row[0], "index": int(row[1]), "x": [float(v) for v in row[2 + np_: e1]],
                  "p": [float(v) for v in row[2: 2 + np_]], "eigenvalues": {"re": [], "im": []},
                  "data": json.loads(row[-1]), "message": row[-2]}
            sp = cls.from_dict(dict(tmp, special_points=[sd])).special_points[0]
            sp.eigenvalues = eig(row[e1: e1 + 2 * neig])
            b.special_points.append(sp)
        return b


def _scalar(v) -> bool:
    return isinstance(v, (bool, int, float, complex, str, np.integer, np.floating, np.complexfloating)) \
        or (isinstance(v, np.ndarray) and v.ndim == 0)


def _cell(v) -> str:
    """A scalar ``data`` value as CSV text: floats by ``repr`` (exact), complex as ``(re+imj)`` of reprs."""
    if isinstance(v, np.ndarray):
        v = v.item()
    if isinstance(v, (bool, np.bool_)):
        return "True" if v else "False"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        return repr(float(v))
    if isinstance(v, (complex, np.complexfloating)):
        return f"complex({float(v.real)!r},{float(v.imag)!r})"
    return "str:" + str(v)


def _uncell(t: str):
    if t.startswith("str:"):
        return t[4:]
    if t in ("True", "False"):
        return t == "True"
    if t.startswith("complex("):
        re_, im_ = t[len("complex("):-1].split(",")
        return complex(float(re_), float(im_))
    try:
        return int(t)
    except ValueError:
        return float(t)


def read_export(path) -> Branch:
    """The branch in an export written by :meth:`Branch.to_npz` (``.npz``) or :meth:`Branch.to_csv`
    (any other name): the API behind a ``--export FILE`` option, e.g.
    ``branch.to_csv(f) if f.endswith('.csv') else branch.to_npz(f)`` and back ``read_export(f)``."""
    if str(path).endswith(".npz"):
        return Branch.from_npz(path)
    return Branch.from_csv(path)
