description: "Comparison 3 (docs/comparison.md): iiwa 14, the parametric mismatch of comparison 1 plus sensor noise; every controller sampled at 1 kHz"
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
uncertainty:
  sensor_noise: {position_std: 1.0e-4, velocity_std: 2.0e-3, period: 1.0e-3}
gains: {k_a: 50.0}
controllers:
  - {kind: rdac, sample_period: 0.001, sampling_remedy: false}
  - {kind: idc, sample_period: 0.001}
  - {kind: slotine_li, sample_period: 0.001}
  - {kind: slotine_li, name: slotine_li_box, sample_period: 0.001, slotine_li: {box: 12.0}}
  - {kind: slotine_li_desired, sample_period: 0.001, slotine_li: {gamma: 0.3}}
duration: 10.0
initial_error: [0.02]
seed: 3
