"""geosim.interface."""
