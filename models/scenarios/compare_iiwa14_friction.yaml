description: "Comparison 2 (docs/comparison.md): iiwa 14, the parametric mismatch of comparison 1 plus joint damping, Coulomb friction and disturbance torques outside the regressor"
robot:
  nominal_model: package://rsdac_drake/iiwa14/iiwa14_nominal.urdf
  mismatch:
    mass_scale: 1.15
    com_offset: [0.0, 0.0, 0.01]
    payload_mass: 2.0
    payload_offset: [0.0, 0.0, 0.05]
    joint_damping: 2.0
trajectory: !Sinusoids
  q0: [0.0, 0.5, 0.0, -1.0, 0.0, 0.6, 0.0]
  amplitude: [0.5, 0.3, 0.4, 0.4, 0.5, 0.4, 0.5]
  frequency: [0.2, 0.25, 0.3, 0.2, 0.35, 0.3, 0.4]
uncertainty:
  friction: {viscous: [1.0], coulomb: [2.0]}
  sinusoids:
    - {amplitude: [2.0], frequency: [0.5]}
  random: {std: [1.0], period: 0.05}
gains: {k_a: 50.0}
controllers:
  - {kind: rdac}
  - {kind: idc}
  - {kind: slotine_li}
  - {kind: slotine_li, name: slotine_li_box, slotine_li: {box: 12.0}}
  - {kind: slotine_li, name: slotine_li_box_tight, slotine_li: {box: 0.5}}
  - {kind: slotine_li_desired, slotine_li: {gamma: 0.3}}
duration: 10.0
initial_error: [0.02]
seed: 2
