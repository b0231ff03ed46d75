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
  - {label: sliding_mode}
