description: "Two-link arm, mismatched model, a fast trajectory (0.7 to 0.8 Hz, peak speeds near 2.5 rad/s)"
robot:
  nominal_model: package://rsdac_drake/two_link/two_link_nominal.urdf
  true_model: package://rsdac_drake/two_link/two_link_true.urdf
trajectory: !Sinusoids
  q0: [0.3, 0.5]
  amplitude: [0.5, 0.5]
  frequency: [0.7, 0.8]
uncertainty:
  friction: {viscous: [0.5], coulomb: [1.0]}
duration: 6.0
initial_error: [0.05, -0.05]
