"""One closed loop in Drake: the robots (models, mismatch), desired
trajectories, the uncertainty blocks T_u, the loop and its simulator
(with the integrator choice), its logs and events mid-run. Imports the
wings below it; reads no YAML and writes no files."""
