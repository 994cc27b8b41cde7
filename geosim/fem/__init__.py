"""geosim.fem."""
