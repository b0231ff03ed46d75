description: "Two-link arm: RDAC, IDC, Slotine-Li and sliding mode tuned over the same box with the same budget (a few minutes on two cores)"
campaign: campaigns/two_link_box.yaml
draws: 4
validation_draws: 8
seed: 7
trials: 12
draw_time_limit: 60.0
controllers:
  - {label: rdac}
  - {label: idc}
  - {label: slotine_li}
  - {label: sliding_mode}
