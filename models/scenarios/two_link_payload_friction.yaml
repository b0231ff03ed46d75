description: "Two-link arm, heavier links, tip payload, damping, friction and a sinusoidal disturbance (the demo)"
robot:
  nominal_model: package://rsdac_drake/two_link/two_link_nominal.urdf
  true_model: package://rsdac_drake/two_link/two_link_true.urdf
trajectory: !Sinusoids
  q0: [0.3, 0.5]
  amplitude: [0.6, 0.8]
  frequency: [0.25, 0.35]
uncertainty:
  friction: {viscous: [0.5], coulomb: [1.0]}
  sinusoids:
    - {amplitude: [2.0, 1.0], frequency: [0.5, 0.7]}
controllers:
  - {kind: rdac}
  - {kind: rdac_nominal}
  - {kind: idc}
  - {kind: pd_gravity}
  - {kind: sliding_mode, sliding_bound: [30.0], sample_period: 0.001}
duration: 10.0
initial_error: [0.05, -0.05]
