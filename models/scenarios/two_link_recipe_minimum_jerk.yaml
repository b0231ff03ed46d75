description: "Two-link arm built from the nominal URDF plus a mismatch recipe; minimum-jerk moves; sensor noise"
robot:
  nominal_model: package://rsdac_drake/two_link/two_link_nominal.urdf
  mismatch:
    mass_scale: 1.4
    com_offset: [0.08, 0.0, 0.0]
    payload_mass: 0.8
    payload_offset: [1.0, 0.0, 0.0]
    joint_damping: 0.3
trajectory: !MinimumJerk
  waypoints: [[0.0, 0.0], [1.0, 0.8], [0.2, 1.4], [-0.4, 0.3], [0.0, 0.0]]
  durations: [1.5, 1.5, 2.0, 1.5]
uncertainty:
  friction: {viscous: [0.4], coulomb: [0.8]}
  sensor_noise: {position_std: 1.0e-4, velocity_std: 2.0e-3, period: 1.0e-3}
duration: 8.0
settle_time: 1.0
# Sensor noise through the robust term's high gain makes the continuous-time
# loop stiff; the RDAC runs sampled at 1 kHz, as the robot's loop would.
controllers:
  - {kind: rdac, name: rdac_1khz, sample_period: 0.001}
  - {kind: rdac_nominal}
  - {kind: idc}
  - {kind: pd_gravity}
  - {kind: sliding_mode, sample_period: 0.001}
