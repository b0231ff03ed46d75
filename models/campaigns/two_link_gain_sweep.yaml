description: "Two-link arm (the demo's mismatch): sweep of the sliding slope μ and the PD gain k_a, RDAC against IDC with the same poles"
scenario: two_link_xi_boundary_layer
draws: 64
seed: 13
sampler: sobol
dimensions:
  - {name: gains.mu, range: [3.0, 30.0], log: true}
  - {name: gains.k_a, range: [5.0, 60.0], log: true}
controllers: [rdac, idc]
duration: 6.0
log_period: 0.01
