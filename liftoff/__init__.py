"""liftoff: off-centred crane lift-off simulation (paper sections 2-3)."""

__version__ = "0.1.0"
