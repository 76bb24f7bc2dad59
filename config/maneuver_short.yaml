# A 7 s version of the Fig. 14 manoeuvre for quick runs and end-to-end tests: every kind of
# segment (world translation, a switch of direction without stopping, pure rotation, translation
# + rotation, stop), with blends inside the kinematics node's default acceleration limits
# (1 m/s^2, 1 rad/s^2). Scenario file layout: omni_vehicle/scenario.py.
scenario:
  name: short
  description: "Fig. 14 in brief: +y, +x, rotation, translation + rotation, stop (7 s)"
  blend_shape: cosine
  segments:
    - {name: move_y, duration_s: 1.5, frame: world, twist: {v_y: 0.4}, blend_s: 0.7}
    - {name: move_x, duration_s: 1.5, frame: world, twist: {v_x: 0.4}, blend_s: 0.9}
    - {name: rotate, duration_s: 1.5, frame: body, twist: {omega: 0.3}, blend_s: 0.7}
    - name: translate_rotate
      duration_s: 1.5
      frame: world
      twist: {v_x: -0.3, v_y: -0.2, omega: -0.2}
      blend_s: 0.8
    - {name: stop, duration_s: 1.0, frame: body, twist: {}, blend_s: 0.7}
