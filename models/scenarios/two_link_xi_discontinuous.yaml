description: "ξ mode: discontinuous signum law (α = 0), RDAC sampled at 1 kHz, with and without a one-sample delay (the paper's law runs away with the delay; the sampling-aware boundary layer keeps it bounded)"
robot:
  nominal_model: package://rsdac_drake/two_link/two_link_nominal.urdf
  true_model: package://rsdac_drake/two_link/two_link_true.urdf
trajectory: !Sinusoids
  q0: [0.3, 0.5]
  amplitude: [0.6, 0.8]
  frequency: [0.25, 0.35]
uncertainty:
  friction: {viscous: [0.5], coulomb: [1.0]}
gains: {xi_alpha: 0.0}
controllers:
  - {kind: rdac, name: rdac_1khz, sample_period: 0.001}
  - {kind: rdac, name: rdac_1khz_delay, sample_period: 0.001, computation_delay: true}
  - kind: rdac
    name: rdac_1khz_delay_leak
    sample_period: 0.001
    computation_delay: true
    gains: {xi_alpha: 0.0, omega_r: 0.02, omega_u: 0.02}
  - {kind: idc}
duration: 8.0
initial_error: [0.05, -0.05]
