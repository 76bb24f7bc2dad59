"""The envelope of a study (sweep.json, sweep.md, figures) from rows whose answer is known.

The rows are made up, not simulated: each output is a known function of the varied values, so
every rating, its case, every list and every sensitivity has one right answer.
"""

import json
import math
from pathlib import Path

import pytest

from omni_vehicle.study.cases import METRIC_COLUMNS
from omni_vehicle.study.envelope import LOW_MARGIN, envelope, envelope_markdown, write_envelope
from omni_vehicle.study.spec import load_study

MASSES = [1000.0, 2000.0, 3000.0]
COM_X = [0.0, 0.5]


def _grid_study(tmp_path: Path):
    p = tmp_path / "grid.yaml"
    p.write_text("study:\n  name: grid\n  scenarios: [fig14, short]\n  vary:\n"
                 f"    payload_mass_kg: {MASSES!r}\n    payload_com_m[0]: {COM_X!r}\n")
    return load_study(p)


def _row(case, **metrics) -> dict:
    row = {"case_id": case.case_id, **case.values, "scenario": case.scenario}
    row.update({c: 0.0 for c in METRIC_COLUMNS})
    row.update(saturated="", status="ok", reason="")
    row.update(metrics)
    return row


def _rows(study) -> list[dict]:
    """wheel torque = mass / 10 (+ 50 on the short scenario), steering torque = 100 + 400 com_x,
    traction margin = 0.6 - com_x - mass / 10,000 (- 0.3 on short); the heaviest off-centre case
    on short saturates its wheel motor, slides, and alone steers at 2.5 rad/s (2.0 elsewhere)."""
    rows = []
    for c in study.cases():
        m, x = c.values["payload_mass_kg"], c.values["payload_com_m[0]"]
        short = c.scenario == "short"
        worst = m == 3000 and x == 0.5 and short
        margin = 0.6 - x - m / 10_000 - (0.3 if short else 0.0)
        rows.append(_row(
            c, wheel_peak_torque_Nm=m / 10 + (50.0 if short else 0.0),
            wheel_rms_torque_Nm=m / 20, wheel_peak_speed_radps=3.0 + x,
            wheel_peak_power_W=m, steer_peak_torque_Nm=100.0 + 400.0 * x,
            steer_rms_torque_Nm=50.0 + 100.0 * x, steer_peak_speed_radps=2.5 if worst else 2.0,
            steer_peak_power_W=500.0 + x, min_traction_margin=max(margin, 0.0),
            time_sliding_s=1.5 if worst else 0.0, saturated="pod1_wheel" if worst else ""))
    return rows


def test_ratings_are_the_largest_value_and_the_case_that_sets_it(tmp_path):
    study = _grid_study(tmp_path)
    rows = _rows(study)
    assert len(rows) == 12
    # a case that did not run counts nowhere, even with a larger number in its row
    rows.append({**rows[0], "case_id": 12, "status": "invalid", "reason": "payload_mass_kg < 0",
                 "wheel_peak_torque_Nm": 1e6})
    env = envelope(study, rows)
    by_id = {r["case_id"]: r for r in rows}
    heavy_short = [r for r in rows[:12] if r["payload_mass_kg"] == 3000 and r["scenario"]
                   == "short"]
    w = env["ratings"]["wheel"]
    assert w["peak_torque_Nm"]["value"] == 350.0  # 3000 / 10 + 50
    # two cases tie (com_x 0 and 0.5): the first case_id sets it
    assert w["peak_torque_Nm"]["case_id"] == min(r["case_id"] for r in heavy_short)
    assert w["continuous_torque_Nm"]["value"] == 150.0
    assert w["peak_speed_radps"]["value"] == 3.5
    assert by_id[w["peak_speed_radps"]["case_id"]]["payload_com_m[0]"] == 0.5
    assert w["peak_power_W"]["value"] == 3000.0
    s = env["ratings"]["steer"]
    assert s["peak_torque_Nm"]["value"] == 300.0 and s["continuous_torque_Nm"]["value"] == 100.0
    assert s["peak_power_W"]["value"] == 500.5
    # the base vehicle's motors beside them (the shipped navy_vehicle.yaml)
    assert w["base_vehicle_limits"]["torque_Nm"] == 1000.0
    assert s["base_vehicle_limits"]["torque_Nm"] == 500.0
    assert env["cases"] == 13 and env["ok"] == 12
    assert env["invalid"] == [{"case_id": 12, "reason": "payload_mass_kg < 0"}]


def test_saturating_slipping_and_low_margin_cases_are_listed(tmp_path):
    study = _grid_study(tmp_path)
    rows = _rows(study)
    env = envelope(study, rows)
    worst = next(r for r in rows if r["payload_mass_kg"] == 3000
                 and r["payload_com_m[0]"] == 0.5 and r["scenario"] == "short")
    assert env["saturating"] == [{"case_id": worst["case_id"], "saturated": "pod1_wheel"}]
    assert [s["case_id"] for s in env["slipping"]] == [worst["case_id"]]
    assert env["cases_without_slip"] == 11
    low = sorted(r["case_id"] for r in rows if r["min_traction_margin"] < LOW_MARGIN)
    assert [s["case_id"] for s in env["low_margin"]] == low
    assert 0 < len(low) < 12
    assert env["min_traction_margin"] == min(r["min_traction_margin"] for r in rows)
    # without the sliding case the largest wheel torque is the other 3000 lb case on short
    assert env["ratings_without_slip"]["wheel"]["peak_torque_Nm"]["value"] == 350.0
    assert env["ratings_without_slip"]["wheel"]["peak_speed_radps"]["value"] == 3.5
    # the sliding case sets the steering speed over every case, not over those without slip
    assert env["ratings"]["steer"]["peak_speed_radps"] == {"value": 2.5,
                                                           "case_id": worst["case_id"]}
    assert env["ratings_without_slip"]["steer"]["peak_speed_radps"] == {"value": 2.0,
                                                                        "case_id": 0}
    # a lifted wheel (utilisation infinite) is listed apart and kept out of the finite minimum
    rows[0]["min_traction_margin"] = -math.inf
    env = envelope(study, rows)
    assert env["lifted_wheel"] == [rows[0]["case_id"]]
    assert math.isfinite(env["min_traction_margin"])
    md = envelope_markdown(study, env, rows)
    assert f"Saturating cases (1): {worst['case_id']} (pod1_wheel)" in md
    assert "Cases with a saturated motor, by class: wheel 1, steer 0." in md
    assert "A wheel with no normal load but ground force" in md


def test_sensitivity_is_the_spread_of_level_means_and_ranks_the_parameter_that_matters(tmp_path):
    study = _grid_study(tmp_path)
    env = envelope(study, _rows(study))
    sens = env["sensitivity"]
    # wheel torque: mass / 10 -> level means 100, 200, 300 (+25 each): spread 200; the
    # scenario adds 50 to every short case: spread 50; com_x does not enter: spread 0
    assert sens["payload_mass_kg"]["wheel_peak_torque_Nm"] == pytest.approx(200.0)
    assert sens["scenario"]["wheel_peak_torque_Nm"] == pytest.approx(50.0)
    assert sens["payload_com_m[0]"]["wheel_peak_torque_Nm"] == pytest.approx(0.0)
    # steering torque: 100 + 400 com_x -> spread 200 over com_x, nothing over mass
    assert sens["payload_com_m[0]"]["steer_peak_torque_Nm"] == pytest.approx(200.0)
    assert sens["payload_mass_kg"]["steer_peak_torque_Nm"] == pytest.approx(0.0)
    ranking = env["sensitivity_ranking"]
    assert ranking["wheel_peak_torque_Nm"] == ["payload_mass_kg", "scenario", "payload_com_m[0]"]
    assert ranking["steer_peak_torque_Nm"][0] == "payload_com_m[0]"


def test_a_sampled_range_is_cut_into_quintiles_for_its_sensitivity(tmp_path):
    p = tmp_path / "range.yaml"
    p.write_text("study:\n  name: range\n  scenarios: [fig14]\n  vary:\n"
                 "    payload_mass_kg: {low: 1000.0, high: 6000.0}\n"
                 "  samples: {method: lhs, n: 50, seed: 3}\n")
    study = load_study(p)
    rows = [_row(c, wheel_peak_torque_Nm=c.values["payload_mass_kg"] / 10)
            for c in study.cases()]
    sens = envelope(study, rows)["sensitivity"]["payload_mass_kg"]
    masses = sorted(r["payload_mass_kg"] for r in rows)
    # Latin hypercube: 10 samples a quintile; the spread is the top quintile's mean minus the
    # bottom one's
    expected = (sum(masses[40:]) - sum(masses[:10])) / 10 / 10
    assert sens["wheel_peak_torque_Nm"] == pytest.approx(expected)
    assert 300.0 < expected < 500.0


def test_written_envelope_has_json_markdown_and_one_figure_per_parameter_and_grid_pair(
        tmp_path):
    study = _grid_study(tmp_path)
    rows = _rows(study)
    rows[0]["min_traction_margin"] = -math.inf
    files = write_envelope(study, rows, tmp_path)
    env = json.loads((tmp_path / "sweep.json").read_text())
    assert env["schema"] == "omni_vehicle.study.sweep/1"
    assert env["min_traction_margin"] is not None  # JSON carries no infinities
    assert env["ratings"]["wheel"]["peak_torque_Nm"]["value"] == 350.0
    md = (tmp_path / "sweep.md").read_text()
    assert md.startswith("# Study grid\n")
    assert "| wheel | peak_torque_Nm | 350 | 1000 |" in md
    figures = sorted(p.name for p in (tmp_path / "figures").iterdir())
    assert figures == ["heatmap_0_1_payload_mass_kg__payload_com_m_0.png",
                       "torque_vs_0_payload_mass_kg.png", "torque_vs_1_payload_com_m_0.png",
                       "traction_margin.png"]
    assert set(files) == {"sweep.json", "sweep.md", *figures}
    for f in figures:
        assert (tmp_path / "figures" / f).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
