description: "Base of the two-link tune: the demo arm with a Mismatch recipe (the campaign varies it), friction, a sinusoidal disturbance; four controllers"
robot:
  nominal_model: package://rsdac_drake/two_link/two_link_nominal.urdf
  mismatch: {mass_scale: 1.0, payload_mass: 0.5, payload_offset: [1.0, 0.0, 0.0]}
trajectory: !Sinusoids
  q0: [0.3, 0.5]
  amplitude: [0.6, 0.8]
  frequency: [0.25, 0.35]
uncertainty:
  friction: {viscous: [0.5], coulomb: [1.0]}
  sinusoids:
    - {amplitude: [1.0], frequency: [0.5]}
gains: {xi_alpha: 0.1, xi_beta: 0.0}
controllers:
  - {kind: rdac}
  - {kind: idc}
  - {kind: slotine_li}
  - {kind: sliding_mode, sliding_bound: [10.0], sliding_boundary_layer: 0.05}
duration: 1.5
settle_time: 0.75
initial_error: [0.05, -0.05]
log_period: 0.01
