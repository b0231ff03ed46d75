description: "iiwa 14 soak cycle: pick a 2 kg part, place it 10 s later; friction, disturbances, sampled RDAC at 1 kHz (scripts/soak.py repeats it for an hour)"
robot:
  nominal_model: package://rsdac_drake/iiwa14/iiwa14_nominal.urdf
  true_model: package://rsdac_drake/iiwa14/iiwa14_true.urdf
trajectory: !Sinusoids
  q0: [0.0, 0.5, 0.0, -1.0, 0.0, 0.6, 0.0]
  amplitude: [0.5, 0.3, 0.4, 0.4, 0.5, 0.4, 0.5]
  frequency: [0.2, 0.25, 0.3, 0.2, 0.35, 0.3, 0.4]
uncertainty:
  friction: {viscous: [1.0], coulomb: [2.0]}
  sinusoids:
    - {amplitude: [2.0], frequency: [0.5]}
  random: {std: [1.0], period: 0.05}
  torque_limits: true
gains: {k_a: 50.0}
controllers:
  - {kind: rdac, name: rdac_1khz, sample_period: 0.001}
duration: 20.0
initial_error: [0.02]
ball_radius: 0.02
log_period: 0.01
events:
  - !Payload {at: 5.0, mass: 2.0, radius: 0.05}
  - !Payload {at: 15.0, mass: 0.0}
