description: "Comparison 1 (docs/comparison.md): two-link arm, purely parametric mismatch (30% heavier links, shifted coms, 1 kg tip payload, no friction)"
robot:
  nominal_model: package://rsdac_drake/two_link/two_link_nominal.urdf
  mismatch:
    mass_scale: 1.3
    com_offset: [0.05, 0.0, 0.0]
    payload_mass: 1.0
    payload_offset: [1.0, 0.0, 0.0]
    joint_damping: 0.0
trajectory: !Sinusoids
  q0: [0.3, 0.5]
  amplitude: [0.6, 0.8]
  frequency: [0.25, 0.35]
controllers:
  - {kind: rdac}
  - {kind: idc}
  - {kind: slotine_li}
  - {kind: slotine_li_desired, slotine_li: {gamma: 0.3}}
duration: 10.0
initial_error: [0.05, -0.05]
