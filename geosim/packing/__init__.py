"""geosim.packing."""
