"""The error of a bad node configuration (re-exported by :mod:`omni_vehicle.ros.params`)."""

from __future__ import annotations


class ConfigError(ValueError):
    """Invalid node configuration; the message says which parameter and how to fix it."""
