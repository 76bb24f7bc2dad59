# A harder manoeuvre than Fig. 14 for design studies (config/study_payload.yaml): the 1 mph top
# speed with short blends (the kinematics node's 1 m/s^2 and 1 rad/s^2 limits shape them), a
# reversal of direction, a diagonal while turning, and a faster spin. Layout: omni_vehicle/scenario.py.
scenario:
  name: hard
  description: "1 mph strafe, reversal, diagonal while turning, 0.5 rad/s spin, stop (20 s)"
  blend_shape: cosine
  segments:
    - {name: strafe_y, duration_s: 4.0, frame: world, twist: {v_y: 0.447}, blend_s: 0.5}
    - {name: reverse_y, duration_s: 4.0, frame: world, twist: {v_y: -0.447}, blend_s: 0.8}
    - name: diagonal_turn
      duration_s: 5.0
      frame: world
      twist: {v_x: 0.316, v_y: 0.316, omega: 0.3}
      blend_s: 0.5
    - {name: spin, duration_s: 4.0, frame: body, twist: {omega: 0.5}, blend_s: 0.5}
    - {name: stop, duration_s: 3.0, frame: body, twist: {}, blend_s: 0.5}
