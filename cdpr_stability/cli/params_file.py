"""The model of a ROS params file for the analysis commands: ``--params FILE`` takes the plant's section
of the same file ``up --params`` and the nodes take (controller, ω0, Table I values, winders), so that an
analysis and a run of the suite describe one robot.  Options given on the command line override it.

A file whose plant section the plant would refuse at start-up is refused here too, in one line: the values
must make a model (:class:`~cdpr_stability.model.CDPRParams`: positive masses, C_moy > 0, winders around the
origin ...) and its design point must be usable (:func:`~cdpr_stability.model.design_point.check_design_point`,
the plant's own check: the loop builds, the centre is a stable equilibrium with every cable pulling)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from cdpr_stability.rosenv import InputError, load_params_file

#: the plant's ROS parameters an analysis uses (their names are the CLI's options, ``--damping-ratio`` ...)
NUMBERS = ("omega0", "mass", "inertia", "radius", "friction", "damping_ratio", "mean_torque")
#: plant ROS parameter -> CDPRParams field (the plant node's table; importing the node would load rclpy)
MODEL_FIELDS = {"mass": "m", "inertia": "inertia", "radius": "radius", "friction": "b", "damping_ratio": "xi",
                "mean_torque": "c_moy"}
#: what the plant node runs when its section leaves controller / omega0 out (its declared defaults)
PLANT_DEFAULTS = {"controller": "pid", "omega0": 0.5}


def plant_section(sections: dict[str, dict[str, Any]], source: str) -> dict[str, Any]:
    """The plant's parameters: the section ``/cdpr/plant``, else the one section ending in ``/plant``, else
    ``/**``; one-line :class:`InputError` if there is none or the choice is ambiguous."""
    if "/cdpr/plant" in sections:
        return sections["/cdpr/plant"]
    plants = sorted(name for name in sections if name.rsplit("/", 1)[-1] == "plant")
    if len(plants) > 1:
        raise InputError(f"{source}: several plant sections ({', '.join(plants)}): keep one")
    if plants:
        return sections[plants[0]]
    if "/**" in sections:
        return sections["/**"]
    raise InputError(f"{source}: no plant section (/cdpr/plant: ros__parameters: ...)")


def plant_values(path: str | Path) -> dict[str, Any]:
    """{controller, omega0, mass, ..., winders} as found in the file's plant section, checked: numbers
    finite (not booleans, not strings), controller pd | pid, winders a flat list of 2k numbers (x1, y1, ...)
    given back as pairs.  Parameters the analysis does not use (rate_hz, ...) are ignored."""
    source = str(path)
    section = plant_section(load_params_file(path), source)
    values: dict[str, Any] = {}
    for name in NUMBERS:
        if name in section:
            value = section[name]
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise InputError(f"{source}: plant parameter {name}: expected a finite number, got {value!r}")
            values[name] = float(value)
    if "controller" in section:
        if section["controller"] not in ("pd", "pid"):
            raise InputError(f"{source}: plant parameter controller: expected pd or pid, got {section['controller']!r}")
        values["controller"] = section["controller"]
    if "winders" in section:
        flat = section["winders"]
        if (not isinstance(flat, (list, tuple)) or len(flat) < 6 or len(flat) % 2
                or any(isinstance(c, bool) or not isinstance(c, (int, float)) or not math.isfinite(c) for c in flat)):
            raise InputError(f"{source}: plant parameter winders: expected a flat list x1, y1, x2, y2, ... of "
                             f"finite numbers [m], got {flat!r}")
        values["winders"] = tuple(zip(map(float, flat[0::2]), map(float, flat[1::2])))
    check_plant_would_run(values, source)
    return values


def check_plant_would_run(values: dict[str, Any], source: str) -> None:
    """One-line :class:`InputError` if the plant would refuse the configuration of ``values`` (the file's
    plant section over the plant's defaults) at start-up: no model, or an unusable design point."""
    from cdpr_stability.model import CDPRParams, ModelParameterError, validate_omega0
    from cdpr_stability.model.design_point import check_design_point

    parameter_of = {field: name for name, field in MODEL_FIELDS.items()}
    try:
        params = CDPRParams().replace(**{MODEL_FIELDS[name]: values[name] for name in MODEL_FIELDS if name in values},
                                      **({"winders": values["winders"]} if "winders" in values else {}))
        omega0 = validate_omega0(values.get("omega0", PLANT_DEFAULTS["omega0"]))
    except ModelParameterError as error:
        name = parameter_of.get(error.field, error.field)
        why = " ".join(str(error).split()).removeprefix(f"{error.field}: ")
        raise InputError(f"{source}: plant parameter {name}: {why}") from None
    controller = values.get("controller", PLANT_DEFAULTS["controller"])
    refusal = check_design_point(params, controller, omega0, names={**parameter_of, "omega0": "omega0"}).reason
    if refusal:
        raise InputError(f"{source}: the plant would refuse this configuration: its design point (the centre) is "
                         f"unusable: {refusal}")
