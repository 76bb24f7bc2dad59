# A wet patch across the paper's Fig. 14 path (config/maneuver_fig14.yaml): the corner at
# (0, 3) m where the +y move switches to +x within 1 s (0.89 m/s^2 peak) lies on it, so every
# pod is on mu = 0.1 while the manoeuvre needs about 0.21 there: the pods slide and the vehicle
# leaves its path. Elsewhere the vehicle file's tread (mu = 0.57) applies.
# Layout: omni_vehicle/model/surface.py (world-frame polygons in the odom frame; later regions
# win where they overlap). Use: `omni-vehicle demo --surface config/surface_wet_patch.yaml`, or
# the plant/vehicle parameter `surface_file`.
surface:
  regions:
    - name: wet_patch
      polygon_m: [[-1.5, 1.8], [1.8, 1.8], [1.8, 4.6], [-1.5, 4.6]]
      friction_coefficient: 0.1
      kinetic_friction_coefficient: 0.08
