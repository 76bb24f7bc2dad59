"""The recorder's topic discovery: which topics to subscribe to, with which QoS.

A topic is recorded once it has publishers and the recorder's
:class:`~omni_vehicle.bag.topic_filter.TopicFilter` wants it (``topics``, ``topics_regex``,
``exclude``, ``exclude_regex``); its subscription asks for the QoS every publisher matches
(:func:`omni_vehicle.bag.qos.adapt_request_to_offers`, as rosbag2) and its channel carries the
publishers' offered profiles and the type hash. A type that is not installed, or that the bag
refuses, is skipped with a warning.

:class:`RecorderDiscovery` is a mix-in of :class:`omni_vehicle.nodes.recorder.RecorderNode`: it
uses the node's ``writer``, ``config``, ``_filter``, ``_explicit``, ``_recorded``, ``_skipped``,
``_take_batch`` and ``_fail``.
"""

from __future__ import annotations

import time
from typing import Any

from omni_vehicle.bag import BagError, type_description_hash
from omni_vehicle.bag.qos import adapt_request_to_offers
from omni_vehicle.ros.msgtypes import import_message_type, type_hash_string
from omni_vehicle.ros.qos import qos_from_policies, qos_to_dict


class RecorderDiscovery:
    """Graph polling and subscriptions of the recorder node (see the module docstring)."""

    def _wanted(self, name: str) -> bool:
        return self._filter.wanted(name)

    def _own_topic(self, infos: list) -> bool:
        return bool(infos) and all(
            i.node_name == self.get_name() and i.node_namespace == self.get_namespace()
            for i in infos
        )

    def discover(self) -> None:
        """Subscribe to every wanted topic that has publishers and is not recorded yet."""
        if self._closed:
            return
        try:
            for name, types in self.get_topic_names_and_types():
                if name in self._recorded or name in self._skipped or not self._wanted(name):
                    continue
                infos = self.get_publishers_info_by_topic(name)
                if not infos or (not self._filter.explicit and self._own_topic(infos)):
                    continue
                self._start_recording(name, types, infos)
            self._warn_missing()
        except BagError as err:
            self._fail(str(err))
        except Exception as err:  # noqa: BLE001 - a timer callback never raises
            self.get_logger().error(f"topic discovery failed: {err}", throttle_duration_sec=5.0)

    def _warn_missing(self) -> None:
        if self._warned_missing or not self._explicit:
            return
        missing = sorted(self._explicit - set(self._recorded) - self._skipped)
        if missing and time.monotonic() - self._start_s > 5.0:
            self._warned_missing = True
            self.get_logger().warning(f"no publisher yet on {', '.join(missing)}; still waiting")

    def _start_recording(self, name: str, types: list[str], infos: list) -> None:
        msgtype = types[0]
        if len(types) > 1:
            self.get_logger().warning(f"{name} has several types {types}; recording {msgtype}")
        msg_class = import_message_type(msgtype)
        if msg_class is None:
            self._skipped.add(name)
            self.get_logger().warning(f"not recording {name}: type {msgtype} is not installed")
            return
        profiles = [qos_to_dict(i.qos_profile) for i in infos]
        type_hash = type_description_hash(msgtype) or type_hash_string(infos[0].topic_type_hash)
        try:
            self.writer.add_topic(name, msgtype, profiles, type_hash)
        except BagError as err:
            if self.writer.closed:
                raise
            self._skipped.add(name)
            self.get_logger().warning(f"not recording {name}: {err}")
            return
        qos = qos_from_policies(adapt_request_to_offers(profiles), self.config.qos_depth)

        def callback(data: bytes, info: Any, topic: str = name) -> None:
            self._take_batch((topic, data, info))

        self._recorded[name] = self.create_subscription(msg_class, name, callback, qos, raw=True)
        self.get_logger().info(f"recording {name} ({msgtype})")

    @property
    def recorded_topics(self) -> list[str]:
        """Topics subscribed so far."""
        return sorted(self._recorded)
