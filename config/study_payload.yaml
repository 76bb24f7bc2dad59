# Design study: where may the payload sit, and how heavy may it be, for the default motors?
# Payload centre of mass over a 5 x 3 grid of offsets (body frame, m) x three payload masses
# (5,000 / 10,000 / 15,000 lb) x the paper's Fig. 14 manoeuvre and a harder one: 90 cases.
# Run: omni-vehicle sweep config/study_payload.yaml --out runs/study_payload  (docs/studies.md)
study:
  name: payload
  vehicle: ""                              # the shipped navy_vehicle.yaml
  scenarios: [fig14, study_scenario_hard.yaml]
  sizing: limits                           # the vehicle file's motors; saturation is reported
  vary:
    payload_mass_kg: [2267.96185, 4535.9237, 6803.88555]
    payload_com_m[0]: [-0.6, -0.3, 0.0, 0.3, 0.6]
    payload_com_m[1]: [-0.3, 0.0, 0.3]
