# The paper's Navy vehicle (docs/model.md "Default vehicle"): 4 OCILOW pods, 5000 lb with pods,
# 10,000 lb payload, 1 mph top speed. ROS 2 params file: nodes take it with --params-file;
# omni_vehicle.model.load_vehicle() reads the `vehicle` section. SI units, names carry them.
/**:
  ros__parameters:
    vehicle:
      chassis_mass_kg: 1814.36948            # 4000 lb (5000 lb vehicle minus 4 x 250 lb pods)
      chassis_yaw_inertia_kgm2: 1211.0916    # about O: 2.4 m x 1.5 m slab, m (a^2 + b^2) / 12
      payload_mass_kg: 4535.9237             # 10,000 lb
      payload_yaw_inertia_kgm2: 3027.7291    # about its own CoM, same slab
      payload_com_m: [0.0, 0.0]              # (x_c, y_c) of Eq. 21, body frame
      gravity_mps2: 9.80665
      rolling_coefficient: derived           # Eq. 25: derived 2^-5/3 | printed 2^-2/3
      resistance_smoothing_radps: 0.01       # smooth sign x / sqrt(x^2 + eps^2) near rest
      material:                              # Kastalon KAS67591AG polyurethane (paper)
        youngs_modulus_Pa: 63430000.0           # 9200 psi = 63.43 MPa
        poisson_ratio: 0.48                  # assumed
        hysteresis: 0.092
        friction_coefficient: 0.57
      pods:
        defaults:                            # every pod, unless its own entry overrides
          offset_m: 0.15                     # d: steering axis to contact point
          wheel_radius_m: 0.2032             # r = R_o (16 in press-on tire)
          tire: {outer_radius_m: 0.2032, inner_radius_m: 0.1651, width_m: 0.127}
          mass_kg: 113.3980925               # 250 lb
          com_offset_m: 0.15                 # pod CoM at the wheel centre
          yaw_inertia_kgm2: 4.0
          spin_inertia_kgm2: 0.6
          steer_motor: {torque_Nm: 500.0, speed_radps: 6.0, power_W: 1500.0}
          wheel_motor: {torque_Nm: 1000.0, speed_radps: 4.0, power_W: 2500.0}
        pod1: {position_m: [1.0, 0.6]}         # front left (counter-clockwise from here)
        pod2: {position_m: [-1.0, 0.6]}        # rear left
        pod3: {position_m: [-1.0, -0.6]}       # rear right
        pod4: {position_m: [1.0, -0.6]}        # front right
