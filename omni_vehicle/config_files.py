"""Where the package's shipped YAML files are found: one rule for vehicle, scenario and floor files.

A name is looked up in the source tree's ``config/`` (editable installs, tests), then in
``share/omni_vehicle/config`` under the interpreter prefix and every ``AMENT_PREFIX_PATH`` entry
(colcon installs). Standard library only: the report, the model's users and the nodes share it
without importing rclpy.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

#: The shipped default scenario (the paper's Fig. 14 manoeuvre).
DEFAULT_SCENARIO_FILE = "maneuver_fig14.yaml"


def config_dir_candidates() -> list[Path]:
    """Directories that may hold the package's shipped YAML, most specific first.

    The source tree's ``config/`` (editable installs, tests), then ``share/omni_vehicle/config``
    under the interpreter prefix and every ``AMENT_PREFIX_PATH`` entry (colcon installs; the
    directories the ament index would name).
    """
    dirs = [Path(__file__).resolve().parents[1] / "config"]
    prefixes = [sys.prefix] + [
        p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p
    ]
    dirs += [Path(p) / "share" / "omni_vehicle" / "config" for p in prefixes]
    return dirs


DEFAULT_VEHICLE_FILE_NAME = "navy_vehicle.yaml"


def default_vehicle_file() -> Path:
    """The shipped vehicle description ``navy_vehicle.yaml``.

    Found like every shipped file (:func:`shipped_config_file`); if none
    ships, the source tree's ``config/navy_vehicle.yaml``, so the loader's error names it.
    """
    found = shipped_config_file(DEFAULT_VEHICLE_FILE_NAME)
    return found if found is not None else config_dir_candidates()[0] / DEFAULT_VEHICLE_FILE_NAME


def shipped_config_file(name: str | os.PathLike) -> Path | None:
    """The shipped config file called ``name`` (its last component), or None if none ships.

    The one rule by which every shipped file is found (vehicle, scenario, surface): the first
    of :func:`config_dir_candidates` that holds it.
    """
    base = Path(name).name
    for d in config_dir_candidates():
        if (d / base).is_file():
            return d / base
    return None


def shipped_or_given(path: str | os.PathLike) -> Path:
    """``path`` if it names a file, else the shipped config file of that name if there is one.

    So ``surface_file:=surface_wet_patch.yaml`` finds the shipped floor from any directory; a
    path that is neither is returned unchanged (the loader then says it does not exist).
    """
    p = Path(path)
    if p.is_file():
        return p
    return shipped_config_file(p) or p


def default_scenario_path() -> Path:
    """Path of the shipped default scenario ``maneuver_fig14.yaml``.

    Raises
    ------
    ValueError
        When no candidate directory holds it (names the directories searched).
    """
    path = shipped_config_file(DEFAULT_SCENARIO_FILE)
    if path is not None:
        return path
    candidates = [str(d) for d in config_dir_candidates()]
    raise ValueError(f"default scenario {DEFAULT_SCENARIO_FILE} not found in {candidates}")
