"""geosim.scene."""
