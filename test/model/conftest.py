"""Fixtures of the model tests (helpers in model_cases.py)."""

from __future__ import annotations

import pytest
from model_cases import VEHICLES

from omni_vehicle.model import Vehicle


@pytest.fixture(params=sorted(VEHICLES))
def vehicle(request) -> Vehicle:
    """Each test vehicle in turn."""
    return VEHICLES[request.param]()
