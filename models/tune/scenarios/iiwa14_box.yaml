description: "Base of the iiwa tune: the iiwa box campaign's base scenario with four controllers (RDAC, IDC, Slotine-Li, sliding mode with a boundary layer)"
robot:
  nominal_model: package://rsdac_drake/iiwa14/iiwa14_nominal.urdf
  mismatch: {mass_scale: 1.0, payload_mass: 1.0, payload_offset: [0.0, 0.0, 0.05]}
trajectory: !Sinusoids
  q0: [0.0, 0.5, 0.0, -1.0, 0.0, 0.6, 0.0]
  amplitude: [0.5, 0.3, 0.4, 0.4, 0.5, 0.4, 0.5]
  frequency: [0.2, 0.25, 0.3, 0.2, 0.35, 0.3, 0.4]
uncertainty:
  friction: {viscous: [1.0], coulomb: [2.0]}
  sinusoids:
    - {amplitude: [2.0], frequency: [0.5]}
  torque_limits: true
gains: {k_a: 50.0}
controllers:
  - {kind: rdac}
  - {kind: idc}
  - {kind: slotine_li}
  - {kind: sliding_mode, sliding_bound: [20.0], sliding_boundary_layer: 0.05}
duration: 4.0
initial_error: [0.02]
