"""``--export FILE.csv|.npz``: the numbers behind a command's figure, for another tool (MATLAB, pandas).

CSV: one table with a header line (a ``#`` comment line first says what it is); NPZ: arrays by name.
Rays and cycle families are continuation branches, written by the engine's own exporter
(``Branch.to_csv`` / ``Branch.to_npz``), one file per ray (``<stem>_phi<deg>.csv`` when there are several);
the domain's boundaries and the surface's isolines are tables (NPZ: arrays by name, prefixed per level).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np


def _write(path: str | Path, columns: dict[str, np.ndarray], comment: str) -> Path:
    path = Path(path)
    if path.suffix.lower() == ".npz":
        np.savez_compressed(path, **{k: np.asarray(v) for k, v in columns.items()})
        return path
    names = list(columns)
    n = len(next(iter(columns.values()))) if columns else 0
    with path.open("w", encoding="utf-8") as fh:
        fh.write(f"# {comment}\n")
        fh.write(",".join(names) + "\n")
        for i in range(n):
            fh.write(",".join(_cell(columns[k][i]) for k in names) + "\n")
    return path


def _cell(v) -> str:
    if isinstance(v, (str, np.str_)):
        return str(v)
    if isinstance(v, (bool, np.bool_)):
        return str(int(v))
    return repr(float(v))


def _concat(parts: list[dict[str, np.ndarray]]) -> dict[str, np.ndarray]:
    return {k: np.concatenate([p[k] for p in parts]) for k in parts[0]} if parts else {}


def _per_ray(path: str | Path, parts: list[tuple[str, dict[str, np.ndarray]]], comment: str) -> Path:
    if Path(path).suffix.lower() == ".npz":
        return _write(path, {f"{tag}_{k}": v for tag, cols in parts for k, v in cols.items()}, comment)
    return _write(path, _concat([cols for _tag, cols in parts]), comment)


def _tag(deg: float) -> str:
    return "phi" + f"{deg:g}".replace("-", "m").replace(".", "p")


def branch_paths(path: str | Path, angles: list[float]) -> list[Path]:
    """One file per branch: ``path`` itself for one ray, else ``<stem>_phi<deg><suffix>`` per ray."""
    path = Path(path)
    if len(angles) == 1:
        return [path]
    return [path.with_name(f"{path.stem}_{_tag(a)}{path.suffix}") for a in angles]


def _branch_export(path: str | Path, branches: list[tuple[float, object]]) -> list[Path]:
    """Each continuation branch with its own exporter (Branch.to_csv / to_npz: every point's parameters,
    state, eigenvalues or Floquet multipliers, stability, special points; read back by
    ``continuation.read_export``)."""
    out = []
    for p, (_deg, br) in zip(branch_paths(path, [d for d, _ in branches]), branches):
        (br.to_npz if p.suffix.lower() == ".npz" else br.to_csv)(p)
        out.append(p)
    return out


def export_rays(path: str | Path, rays: list[dict]) -> list[Path]:
    """``rays``: the ray command's plot data (``angle_deg``, ``branch``: the engine's equilibrium branch in r)."""
    return _branch_export(path, [(ray["angle_deg"], ray["branch"]) for ray in rays])


def export_cycles(path: str | Path, families: list) -> list[Path]:
    """The limit-cycle branch of each family (its ``eigenvalues`` are the Floquet multipliers)."""
    return _branch_export(path, [(math.degrees(fam.phi), fam.branch) for fam in families])


def export_domain(path: str | Path, dom) -> Path:
    from cdpr_stability.domain import BoundaryKind

    V, K = np.asarray(dom.vertices), np.asarray(dom.kinds, dtype=int)
    names = np.array([BoundaryKind(int(k)).name.lower() for k in K])
    if Path(path).suffix.lower() == ".npz":
        return _write(path, {"usable_q_ref": V, "usable_kind": names, "stable_q_ref": np.asarray(dom.stable_q_ref),
                             "stable_q_eq": np.asarray(dom.stable_q_eq)},
                      "usable boundary (x_r, y_r [m], kind), stable boundary (reference and equilibrium plane [m])")
    return _write(path, {"x_r": V[:, 0], "y_r": V[:, 1], "kind": names},
                  "usable-domain boundary vertices: x_r, y_r [m], kind")


def export_levels(path: str | Path, levels: list[dict]) -> Path:
    parts = []
    for lv in levels:
        if "error" in lv:
            continue
        Q, E = np.asarray(lv["q_ref"]), np.asarray(lv["q_eq"])
        parts.append((f"w{lv['omega0']:.6g}".replace(".", "p"), {
            "omega0": np.full(len(Q), float(lv["omega0"])), "x_r": Q[:, 0], "y_r": Q[:, 1],
            "x": E[:, 0], "y": E[:, 1]}))
    return _per_ray(path, parts, "stability boundary per ω0: omega0 [rad/s], x_r, y_r (reference) [m], "
                                 "x, y (equilibrium) [m]")
