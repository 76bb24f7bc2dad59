"""Property tests: the reader never fails with anything but BagError, and truncation keeps a
gap-free prefix of the messages."""

from __future__ import annotations

import tempfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from test_bag_io import linear_x, twist_cdr

from omni_vehicle.bag import BagError, BagReader, BagWriter, qos_profile, recover_bag
from omni_vehicle.bag.reader import MCAP_MAGIC

N = 60


@pytest.fixture(scope="module")
def reference_bag() -> bytes:
    """One small finished MCAP file (many small chunks), as bytes."""
    with tempfile.TemporaryDirectory() as tmp:
        writer = BagWriter(Path(tmp) / "ref", compression="zstd", flush_period_s=1e-6)
        writer.add_topic("/cmd_vel", "geometry_msgs/msg/Twist", [qos_profile()])
        for i in range(N):
            writer.write("/cmd_vel", twist_cdr(i), 10**18 + i)
        writer.close()
        return (Path(tmp) / "ref" / "ref_0.mcap").read_bytes()


def read_or_bag_error(path: Path) -> list[int] | None:
    try:
        return linear_x(BagReader(path).messages())
    except BagError as err:
        assert "\n" not in str(err)
        return None


SETTINGS = settings(max_examples=60, deadline=None,
                    suppress_health_check=[HealthCheck.function_scoped_fixture])


@SETTINGS
@given(cut=st.floats(min_value=0.0, max_value=1.0))
def test_truncation_keeps_a_prefix_and_recovers(reference_bag, tmp_path_factory, cut):
    bag_dir = tmp_path_factory.mktemp("cut") / "bag"
    bag_dir.mkdir()
    data = reference_bag[: int(len(reference_bag) * cut)]
    (bag_dir / "bag_0.mcap").write_bytes(data)
    got = read_or_bag_error(bag_dir)
    if got is None:
        assert len(data) < 200  # only a cut inside magic or header is unreadable
        return
    assert got == list(range(len(got)))
    if len(data) == len(reference_bag):
        assert len(got) == N
    result = recover_bag(bag_dir)
    assert result["message_count"] == len(got)
    assert linear_x(BagReader(bag_dir).messages()) == got


@SETTINGS
@given(blob=st.binary(max_size=2048), with_magic=st.booleans())
def test_random_bytes_give_bag_error_or_nothing(tmp_path_factory, blob, with_magic):
    path = tmp_path_factory.mktemp("rand") / "random.mcap"
    path.write_bytes((MCAP_MAGIC if with_magic else b"") + blob)
    got = read_or_bag_error(path)
    assert got in (None, [])


@SETTINGS
@given(position=st.integers(min_value=0), value=st.integers(min_value=1, max_value=255))
def test_flipped_byte_gives_bag_error_or_valid_messages(reference_bag, tmp_path_factory,
                                                         position, value):
    data = bytearray(reference_bag)
    data[position % len(data)] ^= value
    path = tmp_path_factory.mktemp("flip") / "flip.mcap"
    path.write_bytes(bytes(data))
    try:
        messages = list(BagReader(path).messages())
    except BagError as err:
        assert "\n" not in str(err)
        return
    assert len(messages) <= N
