"""Verification: closed-form references and the cases that compare geosim against them."""
