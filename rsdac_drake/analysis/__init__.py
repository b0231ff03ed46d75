"""What is computed about a controller or a run from plain arrays and
plants: the Theorem 1 / Lemma 1 certificates, the checks before a run
(sampling, stiffness, every controller's loop, trajectory limits) and the
metrics. Imports ``control`` and ``baselines``."""
