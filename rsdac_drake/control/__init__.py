"""The paper's controller: its parameters, the law (eqs. 2, 7-9), the
robust term, the Drake system, the nominal model's dynamics and
feedforward, and the facts of a plant it reads (effort limits, damping,
joints, the model checks). Imports nothing else of this package."""
