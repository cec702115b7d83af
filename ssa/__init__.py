"""ssa-sim: space situational awareness simulation (Wang 2011, ch. 2.4 and 5)."""

__version__ = "0.1.0"
