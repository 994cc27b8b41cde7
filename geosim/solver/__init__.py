"""geosim.solver."""
