"""geosim.geometry."""
