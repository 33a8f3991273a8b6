"""deadbeat: one-step deadbeat control of a 5-link planar biped (reference implementation)."""

__version__ = "0.1.0"
