"""geosim: coupled finite-discrete element analysis of soil-structure interaction around tunnels.

Coordinates throughout: z up, ground surface at z = 0, tunnel axis along y; SI units.
"""

__version__ = "0.1.0"

__all__ = ["__version__"]
