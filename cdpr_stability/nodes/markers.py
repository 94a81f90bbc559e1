"""The suite's messages as RViz / Foxglove markers (pure conversion: no node, no spinning).

Two arrays, both in one frame (the visualizer's ``frame_id``, ``cdpr_base`` by default, the frame of
every position of the suite; set it as RViz's fixed frame, no TF is needed):

``markers/domain`` (latched), :func:`domain_markers`, from ``DomainDescription`` and the winders:

=================  ==========  ================  =============================================================
ns                 id          type              what it means
=================  ==========  ================  =============================================================
(none)             0           DELETEALL         first in every array: a new domain replaces the old one
``boundary``       0, 1, ...   LINE_STRIP        the usable boundary, one piece per run of equal kinds,
                                                 coloured by kind (:data:`KIND_COLOURS`); numbered over the
                                                 boundaries in order (outer first), then along each one
``labels``         0, 1, ...   TEXT_VIEW_FACING  the kind name at the first vertex of each run (where the
                                                 kind changes; the domain message carries no special points)
``workspace``      0           LINE_STRIP        the winder triangle A1 A2 A3 A1 (light grey)
``workspace``      1           SPHERE_LIST       the three winders
``winder_labels``  0, 1, 2     TEXT_VIEW_FACING  "A1", "A2", "A3" at the winders
=================  ==========  ================  =============================================================

A piece holds the vertices of its run plus the first vertex of the next run (of vertex 0 for the
last run of a closed boundary), so the pieces join without gaps and every vertex is drawn exactly
where the domain has it; a one-vertex last run of an open boundary has no piece of its own (it ends
the previous one).

``markers/live``, :func:`live_markers`, from ``PlantState``, ``reference`` and ``verdict`` (only the
markers whose data has arrived):

=============  ==  ================  =================================================================
ns             id  type              what it means
=============  ==  ================  =================================================================
``cables``     0   LINE_LIST         the three cables, winder A_k to the platform (dark grey)
``platform``   0   SPHERE            the platform position q (blue)
``reference``  0   SPHERE            the reference in force q_r, from ``reference`` (green)
``rejected``   0   SPHERE            the last rejected request (magenta; absent if not finite)
``rejected``   1   TEXT_VIEW_FACING  its reason, e.g. ``OUTSIDE_STABLE_DOMAIN: <reason_text>``
=============  ==  ================  =================================================================
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from builtin_interfaces.msg import Time
from cdpr_stability_msgs.msg import BoundaryKind, DomainDescription, PlantConfiguration, PlantState, ReferenceVerdict
from geometry_msgs.msg import Point
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from cdpr_stability.domain.kinds import KIND_NAMES
from cdpr_stability.suite.summary import reason_name

# Colours (r, g, b) by BoundaryKind, matplotlib's "tab" palette as in the CLI's plots.
KIND_COLOURS = {
    BoundaryKind.NONE: (0.5, 0.5, 0.5),                # grey
    BoundaryKind.FOLD: (0.122, 0.467, 0.706),          # blue
    BoundaryKind.HOPF: (0.839, 0.153, 0.157),          # red
    BoundaryKind.BRANCH_POINT: (0.580, 0.404, 0.741),  # purple
    BoundaryKind.TENSION: (1.0, 0.498, 0.055),         # orange
    BoundaryKind.WORKSPACE: (0.173, 0.627, 0.173),     # green
}
TRIANGLE_COLOUR = (0.8, 0.8, 0.8)
CABLE_COLOUR = (0.25, 0.25, 0.25)
PLATFORM_COLOUR = (0.0, 0.3, 0.9)
REFERENCE_COLOUR = (0.1, 0.8, 0.1)
REJECTED_COLOUR = (1.0, 0.0, 1.0)

NS_BOUNDARY, NS_LABELS, NS_WORKSPACE, NS_WINDER_LABELS = "boundary", "labels", "workspace", "winder_labels"
NS_CABLES, NS_PLATFORM, NS_REFERENCE, NS_REJECTED = "cables", "platform", "reference", "rejected"
TRIANGLE_ID, WINDERS_ID = 0, 1
REJECTED_POINT_ID, REJECTED_TEXT_ID = 0, 1


def colour(rgb: Sequence[float], alpha: float = 1.0) -> ColorRGBA:
    return ColorRGBA(r=float(rgb[0]), g=float(rgb[1]), b=float(rgb[2]), a=float(alpha))


def kind_colour(kind: int) -> ColorRGBA:
    """The colour of a boundary kind (:data:`KIND_COLOURS`; an unknown kind is drawn as NONE)."""
    return colour(KIND_COLOURS.get(int(kind), KIND_COLOURS[BoundaryKind.NONE]))


def _marker(frame_id: str, stamp: Time, ns: str, marker_id: int, marker_type: int, rgb: Sequence[float],
            scale: float, points: Sequence[Point] = ()) -> Marker:
    marker = Marker(ns=ns, id=int(marker_id), type=marker_type, action=Marker.ADD, points=list(points))
    marker.header.frame_id, marker.header.stamp = frame_id, stamp
    marker.pose.orientation.w = 1.0
    marker.scale.x = marker.scale.y = marker.scale.z = float(scale)
    marker.color = colour(rgb)
    return marker


def _text(frame_id: str, stamp: Time, ns: str, marker_id: int, text: str, at: Point, rgb: Sequence[float],
          height: float) -> Marker:
    marker = _marker(frame_id, stamp, ns, marker_id, Marker.TEXT_VIEW_FACING, rgb, height)
    marker.text = text
    marker.pose.position = Point(x=at.x, y=at.y + 0.8 * height, z=at.z)
    return marker


def _sphere(frame_id: str, stamp: Time, ns: str, marker_id: int, at: Point, rgb: Sequence[float],
            diameter: float) -> Marker:
    marker = _marker(frame_id, stamp, ns, marker_id, Marker.SPHERE, rgb, diameter)
    marker.pose.position = Point(x=at.x, y=at.y, z=at.z)
    return marker


def kind_runs(kinds: Sequence[int]) -> list[tuple[int, int, int]]:
    """(first, last, kind) of each run of equal kinds, in order (``last`` inclusive)."""
    runs: list[tuple[int, int, int]] = []
    for i, kind in enumerate(kinds):
        if runs and runs[-1][2] == int(kind):
            runs[-1] = (runs[-1][0], i, int(kind))
        else:
            runs.append((i, i, int(kind)))
    return runs


def boundary_pieces(vertices: Sequence[Point], kinds: Sequence[int], closed: bool) -> list[tuple[int, list[Point]]]:
    """(kind, points) of each drawn piece of one boundary polyline (see the module doc)."""
    pieces = []
    n = min(len(vertices), len(kinds))
    for first, last, kind in kind_runs(list(kinds)[:n]):
        points = list(vertices[first:last + 1])
        if last + 1 < n:
            points.append(vertices[last + 1])
        elif closed and n > 1:
            points.append(vertices[0])
        if len(points) >= 2:
            pieces.append((kind, points))
    return pieces


def winders_of(domain: DomainDescription | None, configuration: PlantConfiguration | None) -> list[Point]:
    """The winders A1..A3: the domain's own (``winderK_x/_y`` of its parameter_values), else the plant's
    configuration's, else none."""
    if domain is not None:
        values = dict(zip(domain.parameter_names, domain.parameter_values))
        keys = [(f"winder{k}_x", f"winder{k}_y") for k in (1, 2, 3)]
        if all(x in values and y in values for x, y in keys):
            return [Point(x=float(values[x]), y=float(values[y])) for x, y in keys]
    if configuration is not None:
        return [Point(x=p.x, y=p.y, z=p.z) for p in configuration.winders]
    return []


def domain_markers(domain: DomainDescription | None, winders: Sequence[Point], *, frame_id: str, stamp: Time,
                   line_width: float = 0.003, text_height: float = 0.015) -> MarkerArray:
    """DELETEALL, then the boundary pieces, their labels, the winder triangle and its labels."""
    delete_all = Marker(action=Marker.DELETEALL)
    delete_all.header.frame_id, delete_all.header.stamp = frame_id, stamp
    markers = [delete_all]
    polylines = domain.boundaries if domain is not None else []
    pieces = [piece for p in polylines for piece in boundary_pieces(p.vertices, p.kinds, p.closed)]
    for piece_id, (kind, points) in enumerate(pieces):
        rgb = KIND_COLOURS.get(kind, KIND_COLOURS[BoundaryKind.NONE])
        markers.append(_marker(frame_id, stamp, NS_BOUNDARY, piece_id, Marker.LINE_STRIP, rgb, line_width, points))
        markers.append(_text(frame_id, stamp, NS_LABELS, piece_id, KIND_NAMES.get(kind, str(kind)), points[0], rgb,
                             text_height))
    if len(winders) >= 3:
        corners = list(winders[:3])
        markers.append(_marker(frame_id, stamp, NS_WORKSPACE, TRIANGLE_ID, Marker.LINE_STRIP, TRIANGLE_COLOUR,
                               line_width / 2, corners + corners[:1]))
        markers.append(_marker(frame_id, stamp, NS_WORKSPACE, WINDERS_ID, Marker.SPHERE_LIST, CABLE_COLOUR,
                               4 * line_width, corners))
        markers += [_text(frame_id, stamp, NS_WINDER_LABELS, k, f"A{k + 1}", p, CABLE_COLOUR, text_height)
                    for k, p in enumerate(corners)]
    return MarkerArray(markers=markers)


def _finite(point: Point) -> bool:
    return all(math.isfinite(v) for v in (point.x, point.y, point.z))


def live_markers(state: PlantState | None, winders: Sequence[Point], reference: Point | None,
                 rejected: ReferenceVerdict | None, *, frame_id: str, stamp: Time, line_width: float = 0.003,
                 text_height: float = 0.015, platform_diameter: float = 0.02) -> MarkerArray:
    """Cables and platform (from the state), the reference in force, the last rejected request and its
    reason; a marker whose data has not arrived is left out."""
    markers = []
    if state is not None:
        q = Point(x=state.position.x, y=state.position.y, z=state.position.z)
        if winders:
            cables = [p for winder in winders for p in (Point(x=winder.x, y=winder.y, z=winder.z), q)]
            markers.append(_marker(frame_id, stamp, NS_CABLES, 0, Marker.LINE_LIST, CABLE_COLOUR, line_width,
                                   cables))
        markers.append(_sphere(frame_id, stamp, NS_PLATFORM, 0, q, PLATFORM_COLOUR, platform_diameter))
    if reference is not None:
        markers.append(_sphere(frame_id, stamp, NS_REFERENCE, 0, reference, REFERENCE_COLOUR, platform_diameter / 2))
    if rejected is not None:
        point = rejected.request.point
        if _finite(point):
            markers.append(_sphere(frame_id, stamp, NS_REJECTED, REJECTED_POINT_ID, point, REJECTED_COLOUR,
                                   platform_diameter / 2))
        at = point if _finite(point) else rejected.reference_in_force
        markers.append(_text(frame_id, stamp, NS_REJECTED, REJECTED_TEXT_ID,
                             f"{reason_name(rejected.reason)}: {rejected.reason_text}", at, REJECTED_COLOUR,
                             text_height))
    return MarkerArray(markers=markers)


__all__ = ["KIND_COLOURS", "boundary_pieces", "domain_markers", "kind_colour", "kind_runs", "live_markers",
           "winders_of"]
