"""geosim.stages."""
