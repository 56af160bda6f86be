"""Analyses over the model and the planners: reaction-wheel energy and the C_err maps.

- ``energy``: wheel energy and C_err of eq. (26) and its ingredients
- ``sweep``: the joint-space grids of the C_err maps, locally or on Dask
- ``analyses``: the C_err map and parameter-variation planners
- ``energy_compare``: the wheel-energy comparison of conventional and RNS planners
"""
