"""ros2msg schema text and type hashes, checked against rosbags' independent .msg parser."""

from __future__ import annotations

import pytest
from rosbags.typesys import get_types_from_msg

from cdpr_stability.bag.schema import (
    SEPARATOR,
    SchemaNotFoundError,
    message_dependencies,
    normalize_type_name,
    schema_text,
    type_description_hash,
)


@pytest.mark.parametrize(
    ("type_name", "expected"),
    [
        ("std_msgs/msg/String", {"std_msgs/msg/String"}),
        ("std_msgs/msg/Header", {"std_msgs/msg/Header", "builtin_interfaces/msg/Time"}),
        (
            "geometry_msgs/msg/PoseStamped",
            {
                "geometry_msgs/msg/PoseStamped",
                "std_msgs/msg/Header",
                "builtin_interfaces/msg/Time",
                "geometry_msgs/msg/Pose",
                "geometry_msgs/msg/Point",
                "geometry_msgs/msg/Quaternion",
            },
        ),
        (
            "diagnostic_msgs/msg/DiagnosticArray",
            {
                "diagnostic_msgs/msg/DiagnosticArray",
                "diagnostic_msgs/msg/DiagnosticStatus",
                "diagnostic_msgs/msg/KeyValue",
                "std_msgs/msg/Header",
                "builtin_interfaces/msg/Time",
            },
        ),
    ],
)
def test_schema_parses_back_with_rosbags_and_has_all_dependencies(type_name, expected):
    text = schema_text(type_name)
    types = get_types_from_msg(text, type_name)
    assert set(types) == expected
    # each dependency exactly once, in the rosbag2 layout
    pkg, name = normalize_type_name(type_name)
    for dep in expected - {type_name}:
        dep_pkg, _, dep_name = dep.split("/")
        assert text.count(f"{SEPARATOR}\nMSG: {dep_pkg}/{dep_name}\n") == 1
    assert text.count(SEPARATOR) == len(expected) - 1
    assert not text.startswith(SEPARATOR)


def test_schema_field_layout_matches_rosidl():
    types = get_types_from_msg(schema_text("geometry_msgs/msg/PoseStamped"), "geometry_msgs/msg/PoseStamped")
    consts, fields = types["geometry_msgs/msg/PoseStamped"]
    assert [f[0] for f in fields] == ["header", "pose"]
    consts, fields = types["geometry_msgs/msg/Quaternion"]
    assert [f[0] for f in fields] == ["x", "y", "z", "w"]


def test_short_and_long_type_names_are_equivalent():
    assert schema_text("std_msgs/Header") == schema_text("std_msgs/msg/Header")
    with pytest.raises(ValueError):
        normalize_type_name("not a type")


def test_dependency_parser_handles_arrays_bounds_constants_and_comments():
    text = "\n".join(
        [
            "# a comment with Fake/Type inside",
            "uint8 FOO=1  # constant",
            'string BAR="x#y"   # string constant with a hash',
            "string<=10 bounded",
            "int32[] dyn",
            "float64[3] fixed",
            "Point[<=5] bounded_points",
            "geometry_msgs/Vector3[] vectors",
            "geometry_msgs/msg/Quaternion q",
            "Point again",
            "Header header",
            "bool flag true  # default value",
        ]
    )
    assert message_dependencies(text, "geometry_msgs") == [
        "geometry_msgs/Point",
        "geometry_msgs/Vector3",
        "geometry_msgs/Quaternion",
        "std_msgs/Header",
    ]


def test_project_message_schema_if_built():
    try:
        text = schema_text("cdpr_stability_msgs/msg/PlantState")
    except SchemaNotFoundError:
        pytest.skip("cdpr_stability_msgs is not installed in this prefix")
    types = get_types_from_msg(text, "cdpr_stability_msgs/msg/PlantState")
    assert {"std_msgs/msg/Header", "geometry_msgs/msg/Point", "geometry_msgs/msg/Vector3"} <= set(types)


def test_type_description_hash_comes_from_rosidl_json():
    h = type_description_hash("std_msgs/msg/String")
    assert h.startswith("RIHS01_") and len(h) == len("RIHS01_") + 64
    assert type_description_hash("geometry_msgs/msg/PoseStamped") != h


def test_missing_type_is_a_clear_error():
    with pytest.raises(SchemaNotFoundError, match="NoSuchType"):
        schema_text("std_msgs/msg/NoSuchType")
    assert type_description_hash("std_msgs/msg/NoSuchType") == ""


@pytest.mark.parametrize(
    "type_name", ["std_msgs/msg/String", "geometry_msgs/msg/PoseStamped", "diagnostic_msgs/msg/DiagnosticArray"]
)
def test_type_hash_matches_rosbags_rihs01_of_our_schema(type_name):
    from rosbags.typesys import Stores, get_typestore

    typestore = get_typestore(Stores.EMPTY)
    typestore.register(get_types_from_msg(schema_text(type_name), type_name))
    assert typestore.hash_rihs01(type_name) == type_description_hash(type_name)
