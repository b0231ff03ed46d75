description: "Two-link arm, mismatched model, large step and random disturbance torques"
robot:
  nominal_model: package://rsdac_drake/two_link/two_link_nominal.urdf
  true_model: package://rsdac_drake/two_link/two_link_true.urdf
trajectory: !Sinusoids
  q0: [0.3, 0.5]
  amplitude: [0.6, 0.8]
  frequency: [0.25, 0.35]
uncertainty:
  friction: {viscous: [0.5], coulomb: [1.0]}
  steps:
    - {time: 3.0, torque: [15.0, -8.0]}
    - {time: 6.0, torque: [-25.0, 10.0]}
  random: {std: [3.0, 1.5], period: 0.05}
duration: 9.0
initial_error: [0.05, -0.05]
seed: 1
