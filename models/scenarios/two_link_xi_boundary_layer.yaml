description: "ξ mode: boundary layer (α = 0.1, β = 0), continuous-time RDAC on the demo arm"
robot:
  nominal_model: package://rsdac_drake/two_link/two_link_nominal.urdf
  true_model: package://rsdac_drake/two_link/two_link_true.urdf
trajectory: !Sinusoids
  q0: [0.3, 0.5]
  amplitude: [0.6, 0.8]
  frequency: [0.25, 0.35]
uncertainty:
  friction: {viscous: [0.5], coulomb: [1.0]}
gains: {xi_alpha: 0.1, xi_beta: 0.0}
controllers:
  - {kind: rdac}
  - {kind: idc}
duration: 8.0
initial_error: [0.05, -0.05]
