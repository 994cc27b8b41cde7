"""geosim.sweep."""
