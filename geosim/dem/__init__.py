"""geosim.dem."""
