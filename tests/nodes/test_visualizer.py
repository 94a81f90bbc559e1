"""The visualizer: markers.py on hand-made messages, then the node with the real plant and monitor over DDS."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import pytest
from builtin_interfaces.msg import Time
from cdpr_stability_msgs.msg import (BoundaryKind, BoundaryPolyline, DomainDescription, PlantConfiguration,
                                     PlantState, ReferenceVerdict)
from geometry_msgs.msg import Point, PointStamped
from visualization_msgs.msg import Marker, MarkerArray

from cdpr_stability.nodes.markers import KIND_COLOURS, boundary_pieces, domain_markers, live_markers, winders_of

sys.path.insert(0, str(Path(__file__).parent))
from ros_helpers import LATCHED, ROOT, node_command  # noqa: E402

FRAME = "cdpr_base"
WINDERS = [Point(x=0.5, y=-0.3), Point(x=0.0, y=0.5), Point(x=-0.5, y=-0.3)]


def rgb(marker: Marker) -> tuple[float, float, float]:
    return marker.color.r, marker.color.g, marker.color.b


def xy(point: Point) -> tuple[float, float]:
    return point.x, point.y


def of(array: MarkerArray, ns: str) -> list[Marker]:
    return [m for m in array.markers if m.ns == ns]


def polyline(kinds, closed=True, radius=0.1) -> BoundaryPolyline:
    n = len(kinds)
    vertices = [Point(x=radius * math.cos(2 * math.pi * i / n), y=radius * math.sin(2 * math.pi * i / n))
                for i in range(n)]
    return BoundaryPolyline(vertices=vertices, kinds=list(kinds), closed=closed)


def chain(pieces: list[Marker]) -> list[tuple[float, float]]:
    """The pieces' points joined back into one list (a piece starts where the previous one ended)."""
    points: list[tuple[float, float]] = []
    for piece in pieces:
        these = [xy(p) for p in piece.points]
        points += these[1:] if points and these[0] == points[-1] else these
    return points


def check_boundary_markers(array: MarkerArray, domain: DomainDescription, tolerance: float = 1e-12) -> None:
    """Pieces in order reproduce the domain's vertices (closed ones back to vertex 0), each coloured by the
    kind of the vertices it holds; one label per piece at its first vertex, in the piece's colour."""
    expected, kinds = [], []
    for b in domain.boundaries:
        expected += [xy(v) for v in b.vertices] + ([xy(b.vertices[0])] if b.closed else [])
        kinds += list(b.kinds) + ([b.kinds[0]] if b.closed else [])
    pieces = of(array, "boundary")
    assert [m.id for m in pieces] == list(range(len(pieces)))
    assert all(m.type == Marker.LINE_STRIP and m.header.frame_id == FRAME for m in pieces)
    got = chain(pieces)
    assert len(got) == len(expected)
    assert max(math.dist(a, b) for a, b in zip(got, expected)) <= tolerance
    position = 0
    labels = of(array, "labels")
    assert [m.id for m in labels] == list(range(len(pieces)))
    for piece, label in zip(pieces, labels):
        start = next(i for i in range(position, len(expected)) if math.dist(expected[i], xy(piece.points[0])) <= tolerance)
        kind = kinds[start]
        assert set(kinds[start:start + len(piece.points) - 1]) == {kind}
        assert rgb(piece) == pytest.approx(KIND_COLOURS[kind])
        assert label.type == Marker.TEXT_VIEW_FACING and rgb(label) == pytest.approx(KIND_COLOURS[kind])
        assert label.pose.position.x == pytest.approx(piece.points[0].x)
        position = start + len(piece.points) - 1


# ------------------------------------------------------------------------ markers.py, hand-made messages
def test_a_closed_boundary_is_one_piece_per_run_of_kinds_joined_without_gaps():
    b = polyline([BoundaryKind.FOLD, BoundaryKind.FOLD, BoundaryKind.HOPF, BoundaryKind.TENSION,
                  BoundaryKind.TENSION, BoundaryKind.WORKSPACE])
    pieces = boundary_pieces(b.vertices, b.kinds, b.closed)
    assert [k for k, _ in pieces] == [BoundaryKind.FOLD, BoundaryKind.HOPF, BoundaryKind.TENSION, BoundaryKind.WORKSPACE]
    assert [[b.vertices.index(p) for p in points] for _, points in pieces] == [[0, 1, 2], [2, 3], [3, 4, 5], [5, 0]]


def test_an_open_boundary_ends_at_its_last_vertex_and_a_one_vertex_last_run_ends_the_previous_piece():
    b = polyline([BoundaryKind.HOPF, BoundaryKind.HOPF, BoundaryKind.FOLD], closed=False)
    pieces = boundary_pieces(b.vertices, b.kinds, b.closed)
    assert [(k, [b.vertices.index(p) for p in points]) for k, points in pieces] == [(BoundaryKind.HOPF, [0, 1, 2])]


def test_domain_array_starts_with_deleteall_then_boundary_labels_and_triangle():
    domain = DomainDescription(boundaries=[
        polyline([BoundaryKind.HOPF] * 3 + [BoundaryKind.FOLD] * 2 + [BoundaryKind.BRANCH_POINT]),
        polyline([BoundaryKind.TENSION] * 4, radius=0.05)])
    array = domain_markers(domain, WINDERS, frame_id=FRAME, stamp=Time(sec=3))
    assert array.markers[0].action == Marker.DELETEALL
    assert all(m.header.frame_id == FRAME for m in array.markers)
    check_boundary_markers(array, domain)
    assert [m.text for m in of(array, "labels")] == ["Hopf", "fold", "branch point", "tension"]
    triangle, winders = of(array, "workspace")
    assert (triangle.id, triangle.type, winders.id, winders.type) == (0, Marker.LINE_STRIP, 1, Marker.SPHERE_LIST)
    assert [xy(p) for p in triangle.points] == [xy(p) for p in WINDERS + WINDERS[:1]]
    assert [(m.id, m.text) for m in of(array, "winder_labels")] == [(0, "A1"), (1, "A2"), (2, "A3")]


def test_every_kind_has_its_own_colour():
    assert len(set(KIND_COLOURS.values())) == len(KIND_COLOURS) == 6


def test_without_a_domain_the_array_only_clears_and_draws_the_triangle():
    array = domain_markers(None, WINDERS, frame_id=FRAME, stamp=Time())
    assert [m.ns for m in array.markers] == ["", "workspace", "workspace", "winder_labels", "winder_labels",
                                             "winder_labels"]
    assert [m.action for m in domain_markers(None, [], frame_id=FRAME, stamp=Time()).markers] == [Marker.DELETEALL]


def test_winders_come_from_the_domain_parameters_else_from_the_configuration():
    configuration = PlantConfiguration(winders=WINDERS)
    domain = DomainDescription(parameter_names=["m", "winder1_x", "winder1_y", "winder2_x", "winder2_y",
                                                "winder3_x", "winder3_y"],
                               parameter_values=[1.0, 1.0, 0.0, 0.0, 1.0, -1.0, 0.0])
    assert [xy(p) for p in winders_of(domain, configuration)] == [(1.0, 0.0), (0.0, 1.0), (-1.0, 0.0)]
    assert [xy(p) for p in winders_of(DomainDescription(), configuration)] == [xy(p) for p in WINDERS]
    assert winders_of(None, None) == []


def test_live_array_draws_cables_platform_reference_and_the_rejected_request_with_its_reason():
    state = PlantState(position=Point(x=0.02, y=-0.01))
    rejected = ReferenceVerdict(accepted=False, reason=ReferenceVerdict.REASON_OUTSIDE_STABLE_DOMAIN,
                                reason_text="outside stable: hopf")
    rejected.request.point = Point(x=0.3, y=0.0)
    array = live_markers(state, WINDERS, Point(x=0.04), rejected, frame_id=FRAME, stamp=Time())
    assert [(m.ns, m.id) for m in array.markers] == [("cables", 0), ("platform", 0), ("reference", 0),
                                                     ("rejected", 0), ("rejected", 1)]
    cables = array.markers[0]
    assert cables.type == Marker.LINE_LIST
    assert [xy(p) for p in cables.points] == [p for w in WINDERS for p in (xy(w), (0.02, -0.01))]
    assert xy(array.markers[1].pose.position) == (0.02, -0.01) and array.markers[1].type == Marker.SPHERE
    assert xy(array.markers[2].pose.position) == (0.04, 0.0)
    point, text = array.markers[3:]
    assert xy(point.pose.position) == (0.3, 0.0) and rgb(point) == rgb(text)
    assert text.type == Marker.TEXT_VIEW_FACING and text.text == "OUTSIDE_STABLE_DOMAIN: outside stable: hopf"


def test_a_non_finite_rejected_request_is_only_text_at_the_reference_in_force_and_missing_data_is_left_out():
    rejected = ReferenceVerdict(accepted=False, reason=ReferenceVerdict.REASON_NOT_FINITE, reason_text="nan",
                                reference_in_force=Point(x=0.01, y=0.02))
    rejected.request.point = Point(x=math.nan)
    array = live_markers(None, WINDERS, None, rejected, frame_id=FRAME, stamp=Time())
    assert [(m.ns, m.id, m.type) for m in array.markers] == [("rejected", 1, Marker.TEXT_VIEW_FACING)]
    assert array.markers[0].pose.position.x == 0.01
    assert live_markers(None, [], None, None, frame_id=FRAME, stamp=Time()).markers == []


# ------------------------------------------------------------------------------ the node over DDS
@pytest.fixture(scope="module")
def cache_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("domain_cache")


class Viewer:
    def __init__(self, ros_processes, test_node, cache_dir):
        self.node = test_node
        ros_processes.start(node_command("plant", "time_scale:=10.0", "rate_hz:=50.0"), "plant", cwd=ROOT)
        ros_processes.start(node_command("monitor", f"cache_dir:={cache_dir}", "max_reference_age_s:=5.0"),
                            "monitor", cwd=ROOT)
        self.visualizer = ros_processes.start(node_command("visualizer", "rate_hz:=20.0"), "visualizer", cwd=ROOT)
        n = test_node.node
        self.domain_arrays: list[MarkerArray] = []
        self.live: list[MarkerArray] = []
        self.domains: list[DomainDescription] = []
        self.configurations: list[PlantConfiguration] = []
        self.states: list[PlantState] = []
        self.verdicts: list[ReferenceVerdict] = []
        n.create_subscription(MarkerArray, "/cdpr/markers/domain", self.domain_arrays.append, LATCHED)
        n.create_subscription(MarkerArray, "/cdpr/markers/live", self.live.append, 50)
        n.create_subscription(DomainDescription, "/cdpr/domain", self.domains.append, LATCHED)
        n.create_subscription(PlantConfiguration, "/cdpr/configuration", self.configurations.append, LATCHED)
        n.create_subscription(PlantState, "/cdpr/state", self.states.append, 200)
        n.create_subscription(ReferenceVerdict, "/cdpr/verdict", self.verdicts.append, 50)
        self.requests = n.create_publisher(PointStamped, "/cdpr/reference_request", 10)

    def drawn_domain(self, timeout=180.0) -> MarkerArray:
        def drawn():
            return (self.domains and self.configurations and self.domain_arrays
                    and of(self.domain_arrays[-1], "boundary"))

        assert self.node.spin_until(drawn, timeout), self.log()
        return self.domain_arrays[-1]

    def log(self) -> str:
        return Path(self.visualizer.log_path).read_text()[-2000:]

    def request(self, x, y) -> ReferenceVerdict:
        msg = PointStamped()
        msg.header.frame_id = FRAME
        msg.header.stamp = self.node.node.get_clock().now().to_msg()
        msg.point.x, msg.point.y = x, y
        count = len(self.verdicts)
        assert self.node.spin_until(lambda: self.requests.get_subscription_count() > 0, 10.0)
        self.requests.publish(msg)
        assert self.node.spin_until(lambda: len(self.verdicts) > count, 10.0), "no verdict"
        return self.verdicts[-1]

    def live_with(self, condition, timeout=10.0) -> MarkerArray:
        start = len(self.live)
        assert self.node.spin_until(lambda: any(condition(a) for a in self.live[start:]), timeout), self.log()
        return next(a for a in self.live[start:] if condition(a))


@pytest.fixture
def viewer(ros_processes, test_node, cache_dir):
    return Viewer(ros_processes, test_node, cache_dir)


def test_domain_markers_are_the_monitors_domain_coloured_by_kind_with_the_plants_triangle(viewer):
    array = viewer.drawn_domain()
    domain = viewer.domains[-1]
    assert array.markers[0].action == Marker.DELETEALL
    assert {m.header.frame_id for m in array.markers} == {FRAME}
    assert {m.ns for m in array.markers[1:]} == {"boundary", "labels", "workspace", "winder_labels"}
    check_boundary_markers(array, domain)
    assert BoundaryKind.HOPF in {k for b in domain.boundaries for k in b.kinds}
    assert KIND_COLOURS[BoundaryKind.HOPF] in {tuple(round(c, 3) for c in rgb(m)) for m in of(array, "boundary")}
    triangle = next(m for m in of(array, "workspace") if m.id == 0)
    winders = [xy(p) for p in viewer.configurations[-1].winders]
    assert [xy(p) for p in triangle.points] == winders + winders[:1]
    # rclpy's logger name in a namespace is <namespace>.<node>, as the launch file's nodes log
    assert viewer.node.spin_until(lambda: "[cdpr.visualizer]: domain " in viewer.log(), 5.0), viewer.log()


def test_live_markers_follow_the_plant_and_show_the_reference_and_the_last_rejection(viewer):
    viewer.drawn_domain()
    winders = [xy(p) for p in viewer.configurations[-1].winders]

    def has(ns):
        return lambda array: bool(of(array, ns))

    array = viewer.live_with(has("cables"))
    cables, platform = of(array, "cables")[0], of(array, "platform")[0]
    q = xy(platform.pose.position)
    assert (cables.type, cables.id, platform.type, platform.id) == (Marker.LINE_LIST, 0, Marker.SPHERE, 0)
    assert [xy(p) for p in cables.points] == [p for w in winders for p in (w, q)]
    assert any(xy(s.position) == q for s in viewer.states), "the platform is not at a published state's position"
    assert {m.header.frame_id for m in array.markers} == {FRAME}

    assert viewer.request(0.04, 0.0).accepted
    array = viewer.live_with(lambda a: any(xy(m.pose.position) == (0.04, 0.0) for m in of(a, "reference")))
    assert of(array, "rejected") == []
    verdict = viewer.request(0.3, 0.0)
    assert not verdict.accepted
    array = viewer.live_with(has("rejected"))
    point, text = sorted(of(array, "rejected"), key=lambda m: m.id)
    assert (point.id, point.type, xy(point.pose.position)) == (0, Marker.SPHERE, (0.3, 0.0))
    assert text.id == 1 and text.text.startswith("OUTSIDE_STABLE_DOMAIN: ")
    assert xy(of(array, "reference")[0].pose.position) == (0.04, 0.0)  # the rejection kept the reference


# ------------------------------------------------------------------ parameters, `cdpr-stability up`
def test_the_shipped_params_file_suits_the_visualizer_and_a_bad_rate_is_refused(ros_env):
    import subprocess

    from cdpr_stability.cli.launcher import find_config

    base = [sys.executable, "-m", "cdpr_stability.nodes.visualizer", "--check-parameters", "--ros-args",
            "-r", "__ns:=/cdpr", "--params-file", str(find_config("params.yaml"))]
    ok = subprocess.run(base, env=ros_env, capture_output=True, text=True, timeout=60)
    assert ok.returncode == 0, ok.stderr
    bad = subprocess.run(base + ["-p", "rate_hz:=0.0"], env=ros_env, capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2 and "rate_hz" in bad.stderr


def test_up_starts_the_visualizer_only_when_asked(tmp_path):
    from cdpr_stability.cli.launcher import UpOptions, up_commands

    assert "visualizer" not in [name for name, _, _ in up_commands(UpOptions(), tmp_path)]
    commands = {name: argv for name, argv, _ in up_commands(UpOptions(visualizer=True), tmp_path)}
    assert list(commands) == ["recorder", "plant", "monitor", "visualizer"]
    assert commands["visualizer"][1:3] == ["-m", "cdpr_stability.nodes.visualizer"]
    assert "--params-file" in commands["visualizer"]
