description: "iiwa 14 over the uncertainty box of the shipped iiwa14_box campaign, with four controllers to tune"
scenario: ../scenarios/iiwa14_box.yaml
draws: 64
seed: 14
sampler: sobol
dimensions:
  - {name: "robot.mismatch.mass_scale[iiwa_link_1]", range: [0.7, 1.3]}
  - {name: "robot.mismatch.mass_scale[iiwa_link_2]", range: [0.7, 1.3]}
  - {name: "robot.mismatch.mass_scale[iiwa_link_3]", range: [0.7, 1.3]}
  - {name: "robot.mismatch.mass_scale[iiwa_link_4]", range: [0.7, 1.3]}
  - {name: "robot.mismatch.mass_scale[iiwa_link_5]", range: [0.7, 1.3]}
  - {name: "robot.mismatch.mass_scale[iiwa_link_6]", range: [0.7, 1.3]}
  - {name: "robot.mismatch.mass_scale[iiwa_link_7]", range: [0.7, 1.3]}
  - {name: "robot.mismatch.com_offset[0]", range: [-0.01, 0.01]}
  - {name: "robot.mismatch.com_offset[1]", range: [-0.01, 0.01]}
  - {name: "robot.mismatch.com_offset[2]", range: [-0.01, 0.01]}
  - {name: robot.mismatch.payload_mass, range: [0.0, 3.0]}
  - {name: uncertainty.friction.viscous, range: [0.0, 2.0]}
  - {name: uncertainty.friction.coulomb, range: [0.0, 4.0]}
  - {name: "uncertainty.sinusoids[0].amplitude", range: [0.0, 4.0]}
controllers: [rdac, idc, slotine_li, sliding_mode]
log_period: 0.01
draw_time_limit: 300.0
