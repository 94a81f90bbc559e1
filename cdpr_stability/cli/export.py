"""``--export FILE.csv|.npz``: the numbers behind a command's figure, for another tool (MATLAB, pandas).

CSV: one table with a header line (a ``#`` comment line first says what it is); NPZ: arrays by name.
Rays and cycle families are continuation branches: one row per point, a column ``ray`` / ``family``
telling them apart (CSV) or one set of arrays per ray, prefixed ``phi<deg>_`` (NPZ).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np


def _write(path, columns: dict[str, np.ndarray], comment: str) -> Path:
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


def _per_ray(path, parts: list[tuple[str, dict[str, np.ndarray]]], comment: str) -> Path:
    if Path(path).suffix.lower() == ".npz":
        return _write(path, {f"{tag}_{k}": v for tag, cols in parts for k, v in cols.items()}, comment)
    return _write(path, _concat([cols for _tag, cols in parts]), comment)


def _tag(deg: float) -> str:
    return "phi" + f"{deg:g}".replace("-", "m").replace(".", "p")


def export_rays(path, rays: list[dict]) -> Path:
    """``rays``: the ray command's plot data (angle_deg, r, state, n_unstable, inside)."""
    parts = []
    for ray in rays:
        X = np.asarray(ray["state"])
        cols = {"angle_deg": np.full(len(X), float(ray["angle_deg"])), "r": np.asarray(ray["r"])}
        cols.update({f"x{k}": X[:, k] for k in range(X.shape[1])})
        cols.update(n_unstable=np.asarray(ray["n_unstable"]), inside_workspace=np.asarray(ray["inside"]))
        parts.append((_tag(ray["angle_deg"]), cols))
    return _per_ray(path, parts, "ray branches: r [m], state x0..xn (x0, x1: position [m]), n_unstable, "
                                 "inside_workspace")


def export_cycles(path, families: list) -> Path:
    parts = []
    for fam in families:
        n = len(fam.cycles)
        deg = math.degrees(fam.phi)
        parts.append((_tag(deg), {
            "angle_deg": np.full(n, deg), "r": np.array([c.r for c in fam.cycles]),
            "period": np.array([c.period for c in fam.cycles]),
            "position_amplitude": np.array([c.position_amplitude for c in fam.cycles]),
            "stable": np.array([c.stable for c in fam.cycles])}))
    return _per_ray(path, parts, "limit cycles: r [m], period [s], position_amplitude [m], stable")


def export_domain(path, dom) -> Path:
    from cdpr_stability.domain import BoundaryKind

    V, K = np.asarray(dom.vertices), np.asarray(dom.kinds, dtype=int)
    names = np.array([BoundaryKind(int(k)).name.lower() for k in K])
    if Path(path).suffix.lower() == ".npz":
        return _write(path, {"usable_q_ref": V, "usable_kind": names, "stable_q_ref": np.asarray(dom.stable_q_ref),
                             "stable_q_eq": np.asarray(dom.stable_q_eq)},
                      "usable boundary (x_r, y_r [m], kind), stable boundary (reference and equilibrium plane [m])")
    return _write(path, {"x_r": V[:, 0], "y_r": V[:, 1], "kind": names},
                  "usable-domain boundary vertices: x_r, y_r [m], kind")


def export_levels(path, levels: list[dict]) -> Path:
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
