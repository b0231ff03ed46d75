description: "Comparison 2 (docs/comparison.md): two-link arm, the parametric mismatch of comparison 1 plus joint damping, Coulomb friction and disturbance torques outside the regressor"
robot:
  nominal_model: package://rsdac_drake/two_link/two_link_nominal.urdf
  mismatch:
    mass_scale: 1.3
    com_offset: [0.05, 0.0, 0.0]
    payload_mass: 1.0
    payload_offset: [1.0, 0.0, 0.0]
    joint_damping: 0.5
trajectory: !Sinusoids
  q0: [0.3, 0.5]
  amplitude: [0.6, 0.8]
  frequency: [0.25, 0.35]
uncertainty:
  friction: {viscous: [0.5], coulomb: [1.0]}
  sinusoids:
    - {amplitude: [2.0, 1.0], frequency: [0.5, 0.7]}
  random: {std: [1.0, 0.5], period: 0.05}
controllers:
  - {kind: rdac}
  - {kind: idc}
  - {kind: slotine_li}
  - {kind: slotine_li, name: slotine_li_box, slotine_li: {box: 4.0}}
  - {kind: slotine_li, name: slotine_li_box_tight, slotine_li: {box: 0.5}}
  - {kind: slotine_li_desired, slotine_li: {gamma: 0.3}}
duration: 10.0
initial_error: [0.05, -0.05]
seed: 2
