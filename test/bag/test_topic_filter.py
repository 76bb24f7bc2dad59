"""The recorder's topic rule (ROS-free): lists, topics_regex, exclude, exclude_regex."""

from __future__ import annotations

import pytest

from omni_vehicle.bag.topic_filter import TopicFilter

NAMES = ["/odom", "/joint_states", "/pod1/traction", "/pod2/traction", "/rosout", "/cmd_vel"]


def recorded(**kw):
    f = TopicFilter(**kw)
    return [n for n in NAMES if f.wanted(n)]


def test_everything_but_the_excluded_when_nothing_is_listed():
    assert recorded(exclude=["/rosout"]) == [n for n in NAMES if n != "/rosout"]


def test_list_or_regex_then_exclusions():
    assert recorded(topics=["/odom"], topics_regex="traction$") == [
        "/odom", "/pod1/traction", "/pod2/traction"]
    assert recorded(topics_regex="traction", exclude_regex="pod2") == ["/pod1/traction"]
    assert recorded(exclude=["/pod[0-9]/.*", "/rosout"]) == ["/odom", "/joint_states",
                                                             "/cmd_vel"]


@pytest.mark.parametrize("param", ["topics_regex", "exclude_regex"])
def test_an_invalid_regex_is_one_line_naming_the_parameter(param):
    with pytest.raises(ValueError, match=rf"^{param} '\(unclosed' is not a regular expression"):
        TopicFilter(**{param: "(unclosed"})
