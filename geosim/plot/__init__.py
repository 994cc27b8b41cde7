"""geosim.plot."""
