description: "Comparison 3 (docs/comparison.md): two-link arm, the parametric mismatch of comparison 1 plus sensor noise; every controller sampled at 1 kHz"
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
uncertainty:
  sensor_noise: {position_std: 1.0e-4, velocity_std: 2.0e-3, period: 1.0e-3}
controllers:
  - {kind: rdac, sample_period: 0.001, sampling_remedy: false}
  - {kind: idc, sample_period: 0.001}
  - {kind: slotine_li, sample_period: 0.001}
  - {kind: slotine_li, name: slotine_li_box, sample_period: 0.001, slotine_li: {box: 4.0}}
  - {kind: slotine_li_desired, sample_period: 0.001, slotine_li: {gamma: 0.3}}
duration: 10.0
initial_error: [0.05, -0.05]
seed: 3
