"""The bridge's hand-written protobuf (``/tf`` and ``/scene``) against the Foxglove SDK's own
``encode()``, byte for byte, and the pacer of its one timer (injected clock)."""

import math

import numpy as np
import pytest

from omni_vehicle.foxglove import _protobuf as pb
from omni_vehicle.foxglove.messages import (
    FrameTransformsBuilder,
    SceneUpdateEncoder,
    scene_update,
)
from omni_vehicle.foxglove.pacing import MIN_TICK_RATE_HZ, Every, tick_rate_hz
from omni_vehicle.model import Pod, Vehicle
from omni_vehicle.viz.frames import static_transforms
from omni_vehicle.viz.scene import CommandedPath, scene_markers

THREE_POD = Vehicle(pods=tuple(
    Pod(position_m=p, offset_m=0.1 + 0.02 * k) for k, p in enumerate(((1.0, 0.0), (-0.5, 0.8),
                                                                       (-0.5, -0.8)))
))


def test_varints_and_fields_match_the_protobuf_wire_format():
    assert pb.varint(0) == b"\x00" and pb.varint(127) == b"\x7f"
    assert pb.varint(128) == b"\x80\x01" and pb.varint(300) == b"\xac\x02"
    assert pb.sub(2, b"") == b"\x12\x00"  # a set sub-message is written even when empty
    assert pb.sub(1, bytes(200))[:3] == b"\x0a\xc8\x01"
    assert pb.string(3, "") == b"" and pb.string(3, "ab") == b"\x1a\x02ab"
    assert pb.doubles((0.0, -0.0, 1.0)) == b"\x19" + np.float64(1.0).tobytes()
    assert pb.double(2, 0.0) == b""


@pytest.mark.parametrize("vehicle", [Vehicle.default(), THREE_POD], ids=["4pods", "3pods"])
def test_frame_transforms_bytes_equal_the_sdk_encoding(vehicle):
    n = vehicle.n_pods
    builder = FrameTransformsBuilder(vehicle, static_transforms(vehicle, "base_link"))
    for pose, beta, phi in (
        ((1.0, -2.0, 0.7), np.linspace(-1, 1, n), np.linspace(3, -3, n)),
        ((0.0, 0.0, 0.0), np.zeros(n), np.zeros(n)),  # the start: zeros are left out
        ((-0.0, 3.0, -0.0), -np.zeros(n), np.linspace(-1e-300, math.pi, n)),
    ):
        assert builder.encode(pose, beta, phi) == builder.build(pose, beta, phi).encode()
    named = FrameTransformsBuilder(vehicle, static_transforms(vehicle, "robot_base_frame" * 9),
                                   odom_frame="world", base_frame="robot_base_frame" * 9)
    pose, beta, phi = (0.3, 0.2, 0.1), np.ones(n), np.ones(n)  # a transform over 127 bytes
    assert named.encode(pose, beta, phi) == named.build(pose, beta, phi).encode()


def _path(n_commands: int, start=(0.0, 0.0, 0.0)):
    path = CommandedPath()
    for k in range(n_commands):
        path.add(0.05 * k, (0.4, 0.0, 0.3), start)
    return path.points(0.05 * n_commands)


@pytest.mark.parametrize("n_pods", [3, 4])
@pytest.mark.parametrize("path_xy", [None, np.zeros((0, 2)), "short", "long", "long_off_origin"])
def test_scene_update_bytes_equal_the_sdk_encoding(n_pods, path_xy):
    vehicle = Vehicle.default() if n_pods == 4 else THREE_POD
    if isinstance(path_xy, str):
        # "long" starts at the origin: its first point has zero coordinates (left out)
        path_xy = {"short": _path(3), "long": _path(400),
                   "long_off_origin": _path(400, (1.5, -0.5, 0.2))}[path_xy]
        assert path_xy.size
    encoder = SceneUpdateEncoder()
    rng = np.random.default_rng(n_pods)
    n = vehicle.n_pods
    for pose, util in (((0.0, 0.0, 0.0), np.zeros(n)), ((1.2, -0.4, 2.0), rng.uniform(0, 1.3, n)),
                       ((1.3, -0.5, 2.1), rng.uniform(0, 1.3, n))):  # the templates reused
        markers = scene_markers(vehicle, pose, rng.uniform(-2, 2, n), rng.normal(0, 500, n),
                                rng.normal(0, 500, n), util, path_xy=path_xy)
        assert encoder.encode(markers, "odom") == scene_update(markers, "odom").encode()
    zeros = np.zeros(n)  # no force: zero-length arrows
    markers = scene_markers(vehicle, (0.0, 0.0, 0.0), zeros, zeros, zeros, zeros, path_xy=path_xy)
    assert encoder.encode(markers, "map") == scene_update(markers, "map").encode()


def test_points_with_zero_coordinates_anywhere_equal_the_one_by_one_encoding():
    rng = np.random.default_rng(3)
    xyz = rng.normal(size=(200, 3))
    xyz[[0, 17, 18, 199], [0, 1, 2, 0]] = 0.0
    xyz[50] = -0.0
    one_by_one = b"".join(pb.sub(5, pb.doubles(p)) for p in xyz.tolist())
    assert pb.points(5, xyz) == one_by_one
    assert pb.points(5, xyz[:5]) == b"".join(pb.sub(5, pb.doubles(p)) for p in xyz[:5].tolist())
    assert pb.points(5, np.zeros((0, 3))) == b""


def _doubles_message(values) -> bytes:
    """A stand-in message: two sub-messages of doubles and a name."""
    return pb.sub(1, pb.doubles(values[:3])) + pb.string(2, "name") + pb.sub(
        3, pb.doubles(values[3:]))


def test_doubles_template_equals_its_encoder_for_every_zero_pattern():
    template = pb.DoublesTemplate(_doubles_message, 7, max_shapes=4)
    rng = np.random.default_rng(1)
    for _ in range(200):
        values = rng.normal(size=7)
        values[rng.random(7) < 0.3] = 0.0
        values[rng.random(7) < 0.1] = -0.0
        assert template.encode(values) == _doubles_message(values.tolist())
    assert len(template._shapes) <= 4  # the oldest patterns forgotten
    with pytest.raises(ValueError):
        template.encode(np.zeros(6))


def test_doubles_template_falls_back_when_a_value_is_written_twice():
    def twice(values):
        return pb.doubles(values) + pb.doubles(values[:1])

    template = pb.DoublesTemplate(twice, 3)
    values = [0.5, 0.0, 2.0]
    assert template.encode(values) == twice(values)
    assert template.encode([0.25, 0.0, 4.0]) == twice([0.25, 0.0, 4.0])


def test_plain_channels_advertise_the_typed_channels_schemas():
    import foxglove
    from foxglove.channels import FrameTransformsChannel, SceneUpdateChannel
    from foxglove.messages import FrameTransforms, SceneUpdate

    ctx = foxglove.Context()
    for typed, message in ((FrameTransformsChannel, FrameTransforms), (SceneUpdateChannel,
                                                                       SceneUpdate)):
        a = typed(f"/typed_{message.__name__}", context=ctx)
        b = foxglove.Channel(f"/plain_{message.__name__}", schema=message.get_schema(),
                             message_encoding="protobuf", context=ctx)
        assert a.message_encoding == b.message_encoding == "protobuf"
        sa, sb = a.schema(), b.schema()
        assert (sa.name, sa.encoding, sa.data) == (sb.name, sb.encoding, sb.data)


class _Clock:
    def __init__(self):
        self.t = 50.0

    def __call__(self):
        return self.t


def _run(every: Every, clock: _Clock, tick_s: float, n: int, jitter=None) -> int:
    runs = 0
    for k in range(n):
        clock.t += tick_s + (0.0 if jitter is None else jitter[k])
        runs += every.due()
    return runs


def test_every_keeps_its_rate_on_a_faster_timer_with_jitter():
    clock = _Clock()
    every = Every(10.0, 30.0, clock=clock)
    jitter = np.random.default_rng(0).uniform(-0.005, 0.005, 3000)
    assert _run(every, clock, 1 / 30, 3000, jitter) == pytest.approx(1000, abs=2)
    clock2 = _Clock()
    same = Every(30.0, 30.0, clock=clock2)  # as fast as the timer: every tick, even early ones
    assert _run(same, clock2, 1 / 30, 300, jitter[:300]) == 300
    clock3 = _Clock()
    odd = Every(7.0, 30.0, clock=clock3)  # not a divisor: the average rate still holds
    assert _run(odd, clock3, 1 / 30, 3000) == pytest.approx(700, abs=2)


def test_every_runs_at_once_then_does_not_burst_after_a_stall():
    clock = _Clock()
    every = Every(5.0, 20.0, clock=clock)
    assert every.due() and not every.due()
    clock.t += 10.0  # a stalled process
    assert every.due()
    assert _run(every, clock, 0.05, 4) == 1  # the next one a period later, no catching up
    with pytest.raises(ValueError, match="rate_hz must be > 0"):
        Every(0.0, 20.0)
    with pytest.raises(ValueError, match="tick_hz must be > 0"):
        Every(1.0, math.nan)


def test_tick_rate_is_the_tf_rate_but_never_too_slow_for_the_queues():
    assert tick_rate_hz(30.0) == 30.0 and tick_rate_hz(200.0) == 200.0
    assert tick_rate_hz(1.0) == MIN_TICK_RATE_HZ
