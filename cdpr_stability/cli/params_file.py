"""The model of a ROS params file for the analysis commands: ``--params FILE`` takes the plant's section
of the same file ``up --params`` and the nodes take (controller, ω0, Table I values, winders), so that an
analysis and a run of the suite describe one robot.  Options given on the command line override it."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from cdpr_stability.rosenv import InputError, load_params_file

#: the plant's ROS parameters an analysis uses (their names are the CLI's options, ``--damping-ratio`` ...)
NUMBERS = ("omega0", "mass", "inertia", "radius", "friction", "damping_ratio", "mean_torque")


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
    return values
