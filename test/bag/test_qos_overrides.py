"""QoS overrides files in rosbag2's --qos-profile-overrides-path format."""

from __future__ import annotations

import pytest

from omni_vehicle.bag.qos import INFINITE_DURATION, load_qos_overrides


def test_a_rosbag2_overrides_file_gives_complete_profiles(tmp_path):
    path = tmp_path / "overrides.yaml"
    path.write_text("/cmd_vel:\n  reliability: best_effort\n  depth: 5\n"
                    "/odom:\n  durability: transient_local\n  history: keep_last\n"
                    "  deadline:\n    sec: 1\n    nsec: 500\n")
    got = load_qos_overrides(str(path))
    assert got["/cmd_vel"]["reliability"] == "best_effort" and got["/cmd_vel"]["depth"] == 5
    assert got["/cmd_vel"]["durability"] == "volatile"  # default filled in
    assert got["/odom"]["deadline"] == {"sec": 1, "nsec": 500}
    assert got["/odom"]["lifespan"] == INFINITE_DURATION


@pytest.mark.parametrize("text, match", [
    ("/a: [1, 2", "not valid YAML"),
    ("- /a\n", "must map topic names to QoS profiles"),
    ("a:\n  depth: 1\n", "topic 'a' must be an absolute name"),
    ("/a:\n  reliability: sometimes\n", "/a: reliability must be one of"),
    ("/a:\n  depth: -1\n", "/a: depth must be an integer >= 0"),
    ("/a:\n  deadline: 3\n", "/a: deadline must be"),
    ("/a:\n  colour: red\n", "/a: unknown key 'colour'"),
])
def test_a_malformed_overrides_file_is_one_line(tmp_path, text, match):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(ValueError, match=match) as info:
        load_qos_overrides(str(path))
    assert "\n" not in str(info.value) and str(path) in str(info.value)


def test_a_missing_overrides_file_is_one_line(tmp_path):
    with pytest.raises(ValueError, match="cannot read it"):
        load_qos_overrides(str(tmp_path / "nope.yaml"))
