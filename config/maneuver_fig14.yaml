# The paper's Fig. 14 target trajectory (section 5): move in +y, an immediate switch to +x, a pure
# rotation, then combined translation and rotation; within the 1 mph (0.44704 m/s) top speed.
# A scenario file for the `maneuver` node (parameter `scenario_file`), not a ROS parameter file:
# ROS parameters cannot hold a list of mappings. Layout: omni_vehicle/scenario.py.
#
# Translations are in world axes, so the path is the same whatever the heading does, and every
# blend has a closed-form endpoint (test/test_scenario.py checks them):
#   end of move_y            (0.0, 3.0, 0)        0.4 m/s * (8 - 1.0/2) s
#   end of move_x            (3.0, 3.2, 0)        +x 0.4 * (8 - 1.0/2), +y 0.4 * 1.0/2
#   end of rotate            (3.2, 3.2, 2.55)     +x 0.4 * 1.0/2; 0.3 rad/s * (9 - 1.0/2)
#   end of translate_rotate  (0.05, 1.1, 0.6)     (-0.3, -0.2) m/s * (11 - 1.0/2) s; 0.3 * 0.5 - 0.2 * 10.5
#   end of stop              (-0.1, 1.0, 0.5)     (-0.3, -0.2) * 1.0/2; -0.2 * 1.0/2
# Total 39 s.
# Heavy-vehicle magnitudes: 0.4 m/s (90 % of top speed), 0.3 rad/s (0.35 m/s at the pods). The
# switch from +y to +x never stops the vehicle: the velocity turns through 90 degrees in 1 s.
# Cosine blends peak at pi/2 * |dv| / blend_s: 0.89 m/s^2 for that switch, <= 0.79 rad/s^2, so
# every blend stays inside the kinematics node's default limits (1 m/s^2, 1 rad/s^2) and the
# vehicle can follow the command exactly as written.
scenario:
  name: fig14
  description: "OCILOW paper Fig. 14: +y, immediate switch to +x, pure rotation, translation + rotation"
  blend_shape: cosine
  segments:
    - name: move_y
      duration_s: 8.0
      frame: world
      twist: {v_x: 0.0, v_y: 0.4, omega: 0.0}
      blend_s: 1.0
    - name: move_x
      duration_s: 8.0
      frame: world
      twist: {v_x: 0.4, v_y: 0.0, omega: 0.0}
      blend_s: 1.0
    - name: rotate
      duration_s: 9.0
      frame: body
      twist: {v_x: 0.0, v_y: 0.0, omega: 0.3}
      blend_s: 1.0
    - name: translate_rotate
      duration_s: 11.0
      frame: world
      twist: {v_x: -0.3, v_y: -0.2, omega: -0.2}
      blend_s: 1.0
    - name: stop
      duration_s: 3.0
      frame: body
      twist: {v_x: 0.0, v_y: 0.0, omega: 0.0}
      blend_s: 1.0
