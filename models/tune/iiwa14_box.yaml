description: "iiwa 14 over its uncertainty box: RDAC, IDC, Slotine-Li and sliding mode tuned with the same budget (4 × 60 trials × 16 draws)"
campaign: campaigns/iiwa14_box.yaml
draws: 16
validation_draws: 32
seed: 14
trials: 60
draw_time_limit: 120.0
controllers:
  - {label: rdac}
  - {label: idc}
  - {label: slotine_li}
  - label: sliding_mode
    space:
      - {name: gains.mu, range: [1.0, 100.0], log: true}
      - {name: gains.k_a, range: [5.0, 500.0], log: true}
      - {name: "sliding_bound[0]", range: [2.0, 200.0], log: true}
      # A thinner boundary layer makes stiff, slow runs.
      - {name: sliding_boundary_layer, range: [0.01, 0.3], log: true}
