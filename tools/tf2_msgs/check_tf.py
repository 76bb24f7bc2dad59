"""End-to-end check after tools/tf2_msgs/build.sh: the plant publishes /tf and /tf_static."""

import sys
import time

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from tf2_msgs.msg import TFMessage

from omni_vehicle.nodes.plant import PlantNode
from omni_vehicle.ros.viz import LATCHED_QOS


def main() -> int:
    rclpy.init()
    plant = PlantNode(parameter_overrides=[Parameter("real_time_factor", value=0.0),
                                           Parameter("publish_clock", value=True)])
    probe = rclpy.create_node("tf_check")
    dynamic, static = [], []
    probe.create_subscription(TFMessage, "/tf", dynamic.append, 100)
    probe.create_subscription(TFMessage, "/tf_static", static.append, LATCHED_QOS)
    ex = SingleThreadedExecutor()
    ex.add_node(plant)
    ex.add_node(probe)
    deadline = time.monotonic() + 30.0
    while (len(dynamic) < 5 or not static) and time.monotonic() < deadline:
        ex.spin_once(timeout_sec=0.05)
    ok = len(dynamic) >= 5 and bool(static)
    if ok:
        pairs = [(t.header.frame_id, t.child_frame_id) for t in dynamic[-1].transforms]
        n = plant.vehicle.n_pods
        ok = pairs[0] == ("odom", "base_link") and len(pairs) == 1 + 2 * n
        ok = ok and static[0].transforms[0].child_frame_id == "chassis"
        print(f"/tf: {len(dynamic)} messages, {pairs[:3]} ... ({len(pairs)} transforms); "
              f"/tf_static: {[t.child_frame_id for t in static[0].transforms]}")
    plant.destroy_node()
    probe.destroy_node()
    rclpy.shutdown()
    if not ok:
        print("error: /tf or /tf_static did not arrive as expected", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
