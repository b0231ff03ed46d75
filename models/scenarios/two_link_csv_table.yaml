description: "Two-link arm, mismatched model, desired trajectory read from a CSV table"
robot:
  nominal_model: package://rsdac_drake/two_link/two_link_nominal.urdf
  true_model: package://rsdac_drake/two_link/two_link_true.urdf
trajectory: !CsvTable
  path: two_link_csv_table.csv
uncertainty:
  friction: {viscous: [0.5], coulomb: [1.0]}
duration: 6.0
