"""geosim.results."""
