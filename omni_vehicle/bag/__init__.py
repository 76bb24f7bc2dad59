"""rosbag2/MCAP bags on bytes and schemas, without rclpy.

Write a bag directory as ``ros2 bag record -s mcap`` (Jazzy) does, read it back (also when the
recorder crashed), recover it, and summarise it:

>>> from omni_vehicle.bag import BagWriter, BagReader           # doctest: +SKIP
>>> with BagWriter("run1") as bag:                               # doctest: +SKIP
...     bag.add_topic("/odom", "nav_msgs/msg/Odometry", qos_yaml)
...     bag.write("/odom", cdr_bytes, log_time_ns)
>>> for msg in BagReader("run1").messages(): ...                 # doctest: +SKIP
"""

from omni_vehicle.bag.errors import BagError
from omni_vehicle.bag.qos import dump_qos_profiles, parse_qos_profiles, qos_profile
from omni_vehicle.bag.reader import BagMessage, BagReader, FileInfo, TopicInfo
from omni_vehicle.bag.recover import bag_info, format_bag_info, recover_bag
from omni_vehicle.bag.schema import schema_text, type_description_hash
from omni_vehicle.bag.writer import BagWriter

__all__ = [
    "BagError",
    "BagMessage",
    "BagReader",
    "BagWriter",
    "FileInfo",
    "TopicInfo",
    "bag_info",
    "dump_qos_profiles",
    "format_bag_info",
    "parse_qos_profiles",
    "qos_profile",
    "recover_bag",
    "schema_text",
    "type_description_hash",
]
