description: "Two-link arm: a 2 kg pick-up, a sensor dropout, an impact, a controller restart, motors derated below what the load needs, the drop"
robot:
  nominal_model: package://rsdac_drake/two_link/two_link_nominal.urdf
  true_model: package://rsdac_drake/two_link/two_link_true.urdf
trajectory: !Sinusoids
  q0: [0.3, 0.5]
  amplitude: [0.6, 0.8]
  frequency: [0.25, 0.35]
uncertainty:
  friction: {viscous: [0.5], coulomb: [1.0]}
  sinusoids:
    - {amplitude: [2.0, 1.0], frequency: [0.5, 0.7]}
controllers:
  - {kind: rdac}
  - {kind: rdac, name: rdac_1khz, sample_period: 0.001}
  - {kind: idc}
duration: 9.5
initial_error: [0.05, -0.05]
ball_radius: 0.03
events:
  - !Payload {at: 2.0, mass: 2.0, radius: 0.05}
  - !SensorDropout {at: 3.5, duration: 0.02, joints: [1]}
  - !Impact {at: 4.5, torque: [15.0, 8.0], duration: 0.02}
  - !Restart {at: 5.5}
  - !Derate {at: 7.0, factor: 0.6}
  - !Payload {at: 8.0, mass: 0.0}
