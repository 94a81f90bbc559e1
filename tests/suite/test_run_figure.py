"""The demo's run figure says which plane its axes are (the domain lives in q_r's, the path in q's)."""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import pytest

from cdpr_stability.cli.suite import load_run_data
from cdpr_stability.suite.plot import run_figure

SAMPLES = Path(__file__).resolve().parents[2] / "bags" / "samples"


def _texts(fig) -> list[str]:
    axes = fig.axes[0]
    return [axes.get_title()] + [t.get_text() for t in axes.texts] + [t.get_text() for t in axes.get_legend().texts]


@pytest.mark.parametrize("controller", ["pd", "pid"])
def test_the_planes_are_named_and_the_pd_equilibrium_explained(controller):
    data = load_run_data(SAMPLES / f"{controller}_demo")
    assert data.controller == controller
    fig = run_figure(data)
    try:
        texts = " | ".join(_texts(fig))
        assert "reference plane" in texts and "platform position q" in texts and "(q_r plane)" in texts
        assert ("equilibrium of q_r, not at q_r" in texts) == (controller == "pd")
        # the legend sits clear of the domain's boundary
        fig.canvas.draw()
        axes = fig.axes[0]
        box = axes.get_legend().get_window_extent().transformed(axes.transData.inverted())
        for vertices, _kinds, _closed in data.boundaries:
            inside = ((vertices[:, 0] > box.x0) & (vertices[:, 0] < box.x1)
                      & (vertices[:, 1] > box.y0) & (vertices[:, 1] < box.y1))
            assert not inside.any(), f"{inside.sum()} boundary vertices under the legend"
    finally:
        plt.close(fig)
