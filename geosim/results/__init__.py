"""Results: the netCDF layout, lining forces, VTK export, and the ``ds.geosim`` accessor.

Importing :mod:`geosim.results.accessor` registers ``xarray.Dataset.geosim``.
"""
