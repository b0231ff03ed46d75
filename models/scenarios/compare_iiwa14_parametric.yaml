description: "Comparison 1 (docs/comparison.md): iiwa 14, purely parametric mismatch (15% heavier links, coms shifted 1 cm, 2 kg tip payload, no friction)"
robot:
  nominal_model: package://rsdac_drake/iiwa14/iiwa14_nominal.urdf
  mismatch:
    mass_scale: 1.15
    com_offset: [0.0, 0.0, 0.01]
    payload_mass: 2.0
    payload_offset: [0.0, 0.0, 0.05]
    joint_damping: 0.0
trajectory: !Sinusoids
  q0: [0.0, 0.5, 0.0, -1.0, 0.0, 0.6, 0.0]
  amplitude: [0.5, 0.3, 0.4, 0.4, 0.5, 0.4, 0.5]
  frequency: [0.2, 0.25, 0.3, 0.2, 0.35, 0.3, 0.4]
gains: {k_a: 50.0}
controllers:
  - {kind: rdac}
  - {kind: idc}
  - {kind: slotine_li}
  - {kind: slotine_li_desired, slotine_li: {gamma: 0.3}}
duration: 10.0
initial_error: [0.02]
