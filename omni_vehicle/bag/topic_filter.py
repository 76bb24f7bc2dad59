"""Which topics the recorder records, without rclpy: names, a regex, and exclusions.

The rule of ``ros2 bag record``: a topic is recorded if it is in ``topics`` or its name matches
``topics_regex`` (``re.search``, as rosbag2's ``std::regex_search``); with neither given, every
topic is. Then ``exclude`` (names, or regular expressions matching the whole name) and
``exclude_regex`` (``re.search``) remove topics, whatever included them.
"""

from __future__ import annotations

import re
from collections.abc import Iterable


def compile_regex(name: str, pattern: str) -> re.Pattern | None:
    """``re.compile(pattern)`` (None for ``""``), or ValueError naming the parameter."""
    if not pattern:
        return None
    try:
        return re.compile(pattern)
    except re.error as err:
        raise ValueError(f"{name} {pattern!r} is not a regular expression: {err}") from None


class TopicFilter:
    """The recording rule of the module docstring.

    Parameters
    ----------
    topics : iterable of str
        Absolute topic names.
    topics_regex, exclude_regex : str
        Regular expressions ("" for none).
    exclude : iterable of str
        Names or whole-name regular expressions.

    Raises
    ------
    ValueError
        For a pattern that is not a regular expression (names the parameter).
    """

    def __init__(self, topics: Iterable[str] = (), topics_regex: str = "",
                 exclude: Iterable[str] = (), exclude_regex: str = ""):
        self.topics = frozenset(topics)
        self.include = compile_regex("topics_regex", topics_regex)
        self.exclude_regex = compile_regex("exclude_regex", exclude_regex)
        self.exclude = [(p, compile_regex("exclude entry", p)) for p in exclude if p]

    @property
    def explicit(self) -> bool:
        """True when only listed topics are recorded (no regex, no 'everything')."""
        return bool(self.topics) and self.include is None

    @property
    def records_all(self) -> bool:
        return not self.topics and self.include is None

    def wanted(self, name: str) -> bool:
        """True if ``name`` is recorded."""
        if not self.records_all and name not in self.topics and not (
                self.include is not None and self.include.search(name)):
            return False
        if self.exclude_regex is not None and self.exclude_regex.search(name):
            return False
        return not any(name == text or pattern.fullmatch(name) for text, pattern in self.exclude)
