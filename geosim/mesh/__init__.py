"""Meshes as numpy arrays: conversion from gmsh/meshio, structured blocks, quality checks."""

from geosim.mesh.arrays import Mesh
from geosim.mesh.structured import box_hex8, rect_quad4

__all__ = ["Mesh", "box_hex8", "rect_quad4"]
