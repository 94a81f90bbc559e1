"""Figure of one suite run (no rclpy): trajectory over the domain, margin and cable tensions.

The caller extracts :class:`RunData` from a bag (``cdpr_stability.cli.suite`` deserialises
the messages); this module only draws, with matplotlib's Agg backend.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from cdpr_stability.domain.kinds import KIND_NAMES

KIND_COLOURS = {  # BoundaryKind value -> colour (the names are KIND_NAMES)
    0: "0.6",
    1: "tab:red",
    2: "tab:purple",
    3: "tab:orange",
    4: "tab:blue",
    5: "tab:brown",
}


@dataclass
class RunData:
    title: str = ""
    t_state: np.ndarray = field(default_factory=lambda: np.zeros(0))  # wall s since the first message
    sim_time: np.ndarray = field(default_factory=lambda: np.zeros(0))  # plant's simulated time of each state
    position: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    reference: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    tensions: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    t_margin: np.ndarray = field(default_factory=lambda: np.zeros(0))
    margin: np.ndarray = field(default_factory=lambda: np.zeros(0))
    boundaries: list[tuple[np.ndarray, np.ndarray, bool]] = field(default_factory=list)  # (vertices, kinds, closed)
    requests: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))  # finite requested points
    accepted: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))
    safety_margin: float | None = None
    winders: np.ndarray | None = None
    controller: str = ""  # "pd" or "pid", from the plant's configuration


def plot_run(data: RunData, path: str | Path) -> Path:
    """Draw the run (:func:`run_figure`) into ``path`` (PNG or SVG by its suffix)."""
    import matplotlib.pyplot as plt

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig = run_figure(data)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def run_figure(data: RunData):
    """The run's figure: the reference plane with the domain, references and the platform's path (one
    pair of axes, said so), the margin of the reference in force and the cable tensions over time."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(13, 6.5), layout="constrained")
    grid = fig.add_gridspec(2, 2, width_ratios=[1.1, 1.0])
    ax_xy = fig.add_subplot(grid[:, 0])
    ax_margin = fig.add_subplot(grid[0, 1])
    ax_tension = fig.add_subplot(grid[1, 1], sharex=ax_margin)

    # -- reference plane: domain boundary coloured per vertex kind, trajectory, references
    seen_kinds: set[int] = set()
    for vertices, kinds, closed in data.boundaries:
        vertices = np.asarray(vertices, dtype=float).reshape(-1, 2)
        kinds = np.asarray(kinds, dtype=int)
        if len(vertices) == 0:
            continue
        loop = np.vstack([vertices, vertices[:1]]) if closed else vertices
        ax_xy.plot(loop[:, 0], loop[:, 1], color="0.75", lw=1.0, zorder=1)
        for kind in np.unique(kinds):
            label, colour = KIND_NAMES.get(int(kind), str(kind)), KIND_COLOURS.get(int(kind), "k")
            mask = kinds == kind
            ax_xy.scatter(vertices[mask, 0], vertices[mask, 1], s=6, color=colour, zorder=2,
                          label=f"domain boundary (q_r plane): {label}" if kind not in seen_kinds else None)
            seen_kinds.add(int(kind))
    if not data.boundaries:
        ax_xy.text(0.5, 0.97, "no domain recorded", transform=ax_xy.transAxes, ha="center", va="top", color="0.4")
    if len(data.position):
        ax_xy.plot(data.position[:, 0], data.position[:, 1], color="tab:green", lw=1.5, label="platform position q", zorder=3)
        ax_xy.plot(*data.position[-1], "o", color="tab:green", ms=5, zorder=4)
    if len(data.reference):
        ax_xy.plot(data.reference[:, 0], data.reference[:, 1], color="k", lw=1.0, ls="--",
                   label="reference in force q_r", zorder=3)
    if len(data.requests):
        ok = np.asarray(data.accepted, dtype=bool)
        if ok.any():
            ax_xy.scatter(data.requests[ok, 0], data.requests[ok, 1], marker="+", s=40, color="tab:green",
                          label="request accepted", zorder=5)
        if (~ok).any():
            ax_xy.scatter(data.requests[~ok, 0], data.requests[~ok, 1], marker="x", s=40, color="tab:red",
                          label="request rejected", zorder=5)
    ax_xy.set_aspect("equal", adjustable="datalim")
    ax_xy.set_xlabel("x [m]")
    ax_xy.set_ylabel("y [m]")
    # The domain lives in the reference plane (q_r), the trajectory in the position plane (q): one pair of
    # axes for both, said so; under a PD the equilibrium of q_r is not q_r itself (no integral action).
    ax_xy.set_title("reference plane (usable domain, q_r) and platform position q, same axes [m]", fontsize=10)
    if data.controller == "pd":
        ax_xy.text(0.5, 0.99, "PD: the platform settles at the equilibrium of q_r, not at q_r (no integral action)",
                   transform=ax_xy.transAxes, ha="center", va="top", fontsize=7, color="0.3")
    ax_xy.grid(True, alpha=0.3)
    ax_xy.legend(loc="upper right", fontsize=7, framealpha=0.85)

    # -- time axis: the plant's simulated time when known (wall time of other topics mapped onto it)
    simulated = len(data.sim_time) == len(data.t_state) and len(data.t_state) > 1

    def time_of(t_wall: np.ndarray) -> np.ndarray:
        return np.interp(t_wall, data.t_state, data.sim_time) if simulated else t_wall

    # -- margin over time
    if len(data.t_margin):
        ax_margin.plot(time_of(data.t_margin), data.margin, color="tab:blue", lw=1.2, label="margin of q_r")
    ax_margin.axhline(0.0, color="tab:red", lw=1.0, label="boundary")
    if data.safety_margin:
        ax_margin.axhline(data.safety_margin, color="tab:orange", lw=1.0, ls="--", label="safety margin")
    ax_margin.set_ylabel("margin [m]")
    ax_margin.set_title("stability margin of the reference in force")
    ax_margin.grid(True, alpha=0.3)
    ax_margin.legend(loc="best", fontsize=8)

    # -- cable tensions over time
    if len(data.t_state):
        for k in range(data.tensions.shape[1]):
            ax_tension.plot(time_of(data.t_state), data.tensions[:, k], lw=1.0, label=f"cable {k + 1}")
    ax_tension.set_xlabel("simulated time [s]" if simulated else "wall time [s]")
    ax_tension.set_ylabel("tension Γ/R [N]")
    ax_tension.set_title("cable tensions")
    ax_tension.grid(True, alpha=0.3)
    ax_tension.legend(loc="best", fontsize=8)

    if data.title:
        fig.suptitle(data.title)
    return fig


def format_table(rows: list[dict]) -> str:
    """Plain-text table of the demo runs (one row per controller)."""
    headers = ["controller", "accepted", "rejected (by reason)", "min margin [m]", "final q [m]", "exit", "bag", "png"]
    lines = []
    for row in rows:
        rejected = ", ".join(f"{name} {n}" for name, n in sorted(row.get("rejected_by_reason", {}).items())) or "-"
        total = sum(row.get("rejected_by_reason", {}).values())
        final = row.get("final_position")
        lines.append([
            row["controller"],
            str(row.get("accepted", 0)),
            f"{total}: {rejected}" if total else "0",
            f"{row['min_margin']:+.4f}" if row.get("min_margin") is not None else "n/a",
            f"({final[0]:+.4f}, {final[1]:+.4f})" if final else "n/a",
            str(row.get("returncode", "")),
            str(row.get("bag", "")),
            str(row.get("png", "")),
        ])
    widths = [max(len(h), *(len(line[i]) for line in lines)) if lines else len(h) for i, h in enumerate(headers)]
    fmt = "  ".join(f"{{:<{w}}}" for w in widths)
    out = [fmt.format(*headers), fmt.format(*("-" * w for w in widths))]
    out += [fmt.format(*line) for line in lines]
    return "\n".join(out)
