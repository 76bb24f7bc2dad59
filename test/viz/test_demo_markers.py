"""The demo records ``markers`` (a demo bag replays in Foxglove's 3D panel), with the bridge on."""

from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore

from omni_vehicle.demo import run_demo, truncate_scenario
from omni_vehicle.scenario import Scenario


def test_demo_bag_has_stable_markers_read_by_independent_readers(tmp_path):
    result = run_demo(tmp_path / "run", truncate_scenario(Scenario.default(), 1.5),
                      report=False, foxglove_port=0)
    typestore = get_typestore(Stores.ROS2_JAZZY)
    arrays = []
    with Reader(result.bag_dir) as reader:
        conns = [c for c in reader.connections if c.topic == "/markers"]
        assert conns and conns[0].msgtype == "visualization_msgs/msg/MarkerArray"
        for conn, _, raw in reader.messages(connections=conns):
            arrays.append(typestore.deserialize_cdr(raw, conn.msgtype))
    assert len(arrays) >= 10  # 10 Hz of sim time over 1.5 s
    keys = [[(m.ns, m.id) for m in a.markers] for a in arrays]
    assert all(k == keys[0] for k in keys)
    assert {m.header.frame_id for a in arrays for m in a.markers} == {"odom"}
    forces = [m for m in arrays[-1].markers if m.ns == "ground_force"]
    assert len(forces) == 4 and all(len(m.points) == 2 for m in forces)
    # the second independent reader (mcap + mcap_ros2) decodes the same count
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    (mcap_file,) = result.bag_dir.glob("*.mcap")
    with open(mcap_file, "rb") as f:
        decoded = [m for _, _, _, m in make_reader(f, decoder_factories=[DecoderFactory()])
                   .iter_decoded_messages(topics=["/markers"])]
    assert len(decoded) == len(arrays)
    assert decoded[-1].markers[0].ns == "chassis"
