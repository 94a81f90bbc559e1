"""The plant process (its real main(): run_node, the node, its parameters) over a model whose design point
fails: the configuration checked at the centre is the given one with C_moy's sign flipped, so no cable has
a pretension. The plant's declared ranges keep C_moy > 0 out of reach from outside; this is how a test
reaches the start-up refusal behind them (exit 2, one line)."""

from __future__ import annotations

import sys

import cdpr_stability.nodes.plant as plant

_check = plant.check_design_point


def _flipped(params, *args, **kwargs):
    return _check(params.replace(c_moy=-params.c_moy), *args, **kwargs)


plant.check_design_point = _flipped
sys.argv[0] = "plant"   # run_node names the node after argv[0]
sys.exit(plant.main())
