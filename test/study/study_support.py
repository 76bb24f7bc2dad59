"""Helpers of the study tests: a tiny study file and a fault-injecting batch evaluator."""

import os
from pathlib import Path

from omni_vehicle.study.cases import evaluate_batch

TINY_SCENARIO = """scenario:
  name: tiny
  segments:
    - {duration_s: 0.4, frame: world, twist: {v_x: 0.3}, blend_s: 0.3}
    - {duration_s: 0.2, frame: body, twist: {omega: 0.2}, blend_s: 0.2}
"""


def write_tiny_study(d: Path, extra: str = "") -> Path:
    """A 6-case study (one invalid vehicle) on a 0.6 s scenario, one case per batch."""
    (d / "tiny_scenario.yaml").write_text(TINY_SCENARIO)
    path = d / "tiny_study.yaml"
    path.write_text(f"""study:
  name: tiny
  scenarios: [tiny_scenario.yaml]
  kinematics: {{hold_s: 0.0}}
  batch_size: 1
  vary:
    payload_mass_kg: [3000.0, 4535.9237, -1.0]
    pods.defaults.offset_m: {{low: 0.12, high: 0.18}}
  samples: {{method: sobol, n: 2, seed: 7}}
{extra}""")
    return path


def crash_once(payload, cases):
    """Kill this worker process the first time it gets case 1 (marker file in the env)."""
    marker = Path(os.environ["STUDY_TEST_CRASH_MARKER"])
    if any(c.case_id == 1 for c in cases) and not marker.exists():
        marker.write_text(str(os.getpid()))
        os._exit(13)
    return evaluate_batch(payload, cases)
