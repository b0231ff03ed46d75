"""Table 9, the speed targets: this run's ratios, measured and met or
not (rows for what the other tables measured)."""

from __future__ import annotations

from .runner import Table

TARGETS = {
    "harness": 1.3,          # project's IDC loop / floor
    "rdac_table_loop": 2.3,  # RDAC (table) loop / floor, continuous
    "rdac_loop": 2.8,        # RDAC (online) loop / floor, continuous
    "rdac_1khz_discrete": 1.0,  # sampled RDAC / project's IDC, 1 kHz plant
    "sampled_default": 1.15,  # sampled default / paper's law, per sample
    "sampled_table_discrete": 1.0,  # sampled default (table) / IDC loop
    "rdac_table_eval": 2.0,  # controller alone / IDC, 7 joints
    "rdac_eval": 3.0,
}


def targets_table(measured):
    """The speed targets against this run's ratios (rows for what was
    measured)."""
    table = Table("Against the targets (iiwa 14, boundary-layer ξ)",
                   ["target", "measured", "met"])
    checks = (
        ("project's IDC loop ≤ 1.3 × floor (logs every 10 ms)",
         "harness: IDC loop, logs every 10 ms", TARGETS["harness"]),
        ("project's IDC loop ≤ 1.3 × floor (logs every 10 ms, dense)",
         "harness: IDC loop, logs every 10 ms, dense", TARGETS["harness"]),
        ("project's IDC loop ≤ 1.3 × floor (no logs)",
         "harness: IDC loop, no logs (log period > duration)",
         TARGETS["harness"]),
        ("RDAC loop, table ≤ 2.3 × floor (logs every 10 ms)",
         "iiwa14 continuous rdac_table / floor", TARGETS["rdac_table_loop"]),
        ("RDAC loop, table ≤ 2.3 × floor (no logs)",
         "harness: RDAC loop (table), no logs", TARGETS["rdac_table_loop"]),
        ("RDAC loop, online ≤ 2.8 × floor (logs every 10 ms)",
         "iiwa14 continuous rdac / floor", TARGETS["rdac_loop"]),
        ("RDAC loop, online ≤ 2.8 × floor (no logs)",
         "harness: RDAC loop (online), no logs", TARGETS["rdac_loop"]),
        ("sampled RDAC ≤ 1.0 × IDC loop, 1 kHz discrete plant",
         "iiwa14 discrete 1 kHz rdac_1khz / idc",
         TARGETS["rdac_1khz_discrete"]),
        ("sampled default ≤ 1.15 × paper's sampled law per sample "
         "(online)", "sampled default / paper's law, online",
         TARGETS["sampled_default"]),
        ("sampled default ≤ 1.15 × paper's sampled law per sample "
         "(table)", "sampled default / paper's law, table",
         TARGETS["sampled_default"]),
        ("sampled RDAC, table ≤ 1.0 × IDC loop, 1 kHz discrete plant",
         "sampled default, table / IDC loop",
         TARGETS["sampled_table_discrete"]),
        ("controller alone, table ≤ 2.0 × IDC (7 joints)",
         "iiwa14 eval rdac_table / idc", TARGETS["rdac_table_eval"]),
        ("controller alone, online ≤ 3.0 × IDC (7 joints)",
         "iiwa14 eval rdac / idc", TARGETS["rdac_eval"]),
    )
    for label, key, target in checks:
        if key in measured:
            value = measured[key]
            table.row(label, f"{value:.2f}",
                      "yes" if value <= target else "no")
    return table
