description: "Two-link arm over a small uncertainty box: link masses ±30 %, payload 0-1 kg, friction, disturbance amplitude"
scenario: ../scenarios/two_link_box.yaml
draws: 64
seed: 21
sampler: sobol
dimensions:
  - {name: robot.mismatch.mass_scale, range: [0.7, 1.3]}
  - {name: robot.mismatch.payload_mass, range: [0.0, 1.0]}
  - {name: uncertainty.friction.viscous, range: [0.0, 1.0]}
  - {name: uncertainty.friction.coulomb, range: [0.0, 2.0]}
  - {name: "uncertainty.sinusoids[0].amplitude", range: [0.0, 2.0]}
controllers: [rdac, idc, slotine_li, sliding_mode]
log_period: 0.01
