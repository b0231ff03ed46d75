description: "Two-link arm: RDAC, IDC, Slotine-Li and sliding mode tuned over the same box with the same budget (minutes on two cores)"
campaign: campaigns/two_link_box.yaml
draws: 4
validation_draws: 8
seed: 7
trials: 8
draw_time_limit: 60.0
controllers:
  - {label: rdac}
  - {label: idc}
  - {label: slotine_li}
  - label: sliding_mode
    space:
      - {name: gains.mu, range: [1.0, 100.0], log: true}
      - {name: gains.k_a, range: [2.0, 200.0], log: true}
      - {name: "sliding_bound[0]", range: [1.0, 100.0], log: true}
      # A thinner boundary layer makes stiff, slow runs.
      - {name: sliding_boundary_layer, range: [0.01, 0.3], log: true}
