"""Diagnostic builders (moved from test_ros_conversions.py) and their re-export."""

import pytest

from omni_vehicle.ros import conversions, diagnostics
from omni_vehicle.ros.diagnostics import (
    ERROR,
    OK,
    diagnostic_array,
    diagnostic_status,
    status_level,
    status_values,
)


def test_diagnostic_status_values_and_level():
    status = diagnostic_status("x/y", ERROR, "slip", {"a": 1.0, "b": True, "c": "text"})
    assert status_level(status) == ERROR
    assert status_values(status) == {"a": "1", "b": "true", "c": "text"}
    assert status_level(diagnostic_status("x", OK, "", {})) == OK


def test_diagnostic_array_holds_the_statuses_with_the_stamp():
    from builtin_interfaces.msg import Time

    statuses = [diagnostic_status(f"s{k}", k, "", {"k": k}) for k in range(3)]
    msg = diagnostic_array(Time(sec=4, nanosec=5), statuses)
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (4, 5)
    assert [status_level(s) for s in msg.status] == [0, 1, 2]
    assert [status_values(s) for s in msg.status] == [{"k": "0"}, {"k": "1"}, {"k": "2"}]


@pytest.mark.parametrize(
    "name",
    ["ERROR", "LEVEL_NAMES", "OK", "STALE", "WARN", "_format_value", "diagnostic_array",
     "diagnostic_status", "status_level", "status_values"],
)
def test_diagnostic_builders_live_in_the_diagnostics_module_only(name):
    assert hasattr(diagnostics, name)
    assert not hasattr(conversions, name)
