"""Ctrl-C on a busy node: exit status 0, promptly, without a FATAL log line or a traceback.

A node is most often interrupted in the middle of a callback when it is busy: the plant as fast
as possible steps and publishes continuously, a 1 kHz kinematics node ticks every millisecond.
SIGINT shuts the context down under the running callback; the node must still leave cleanly
(``ros2 run`` users stop nodes with Ctrl-C all the time and read a FATAL line as a crash).
"""

from __future__ import annotations

import signal

import pytest
from sensor_msgs.msg import JointState
from system_support import Probe, Suite, node_command

BUSY_NODES = {
    "plant_as_fast_as_possible": ("plant", {"real_time_factor": 0.0}, "joint_states"),
    "kinematics_at_1khz": ("kinematics", {"rate_hz": 1000.0}, "pod_setpoints"),
}


@pytest.mark.parametrize("case", sorted(BUSY_NODES))
def test_busy_node_exits_zero_on_sigint_without_fatal_or_traceback(
    executor, ros_context, tmp_path, case
):
    node, params, topic = BUSY_NODES[case]
    ns = f"/sys_sigint_{case}"
    probe = Probe(executor, ros_context, ns)
    received = probe.listen(JointState, topic)
    with Suite(tmp_path) as suite:
        proc = suite.start(node, node_command(node, ns, **params))
        probe.spin_until(lambda: len(received) > 50, 90.0, f"{topic} from the {node}", suite)
        status = proc.stop(signal.SIGINT, timeout_s=15.0)  # SIGKILL (-9) after 15 s
        output = proc.log_path.read_text(errors="replace")
    assert status == 0, f"exit status {status} on SIGINT:\n{output}"
    assert "[FATAL]" not in output and "Traceback" not in output, output
