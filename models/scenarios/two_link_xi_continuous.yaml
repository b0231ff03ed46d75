description: "ξ mode: continuous law tending to signum (α = 0.1, β = 0.5), RDAC sampled at 1 kHz, long run"
robot:
  nominal_model: package://rsdac_drake/two_link/two_link_nominal.urdf
  true_model: package://rsdac_drake/two_link/two_link_true.urdf
trajectory: !Sinusoids
  q0: [0.3, 0.5]
  amplitude: [0.6, 0.8]
  frequency: [0.25, 0.35]
uncertainty:
  friction: {viscous: [0.5], coulomb: [1.0]}
gains: {xi_alpha: 0.1, xi_beta: 0.5}
controllers:
  - {kind: rdac, name: rdac_1khz, sample_period: 0.001}
  - {kind: idc}
duration: 20.0
log_period: 0.004
initial_error: [0.05, -0.05]
