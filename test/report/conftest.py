"""Fixtures of the report tests: synthetic bags (built by :mod:`report_bag`)."""

from __future__ import annotations

import pytest
from report_bag import write_bag


@pytest.fixture(scope="module")
def synthetic_bag(tmp_path_factory):
    """(bag directory, Truth) with every topic."""
    path = tmp_path_factory.mktemp("bags") / "full"
    return path, write_bag(path)


@pytest.fixture
def make_bag(tmp_path):
    """Write a bag with only some topics: ``make_bag({"/joint_states"}) -> (path, Truth)``."""

    def make(topics: set[str]):
        path = tmp_path / "partial"
        return path, write_bag(path, topics)

    return make
