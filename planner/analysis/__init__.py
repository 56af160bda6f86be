"""Analyses over the model and the planners: reaction-wheel energy and the C_err maps.

- ``energy``: the wheel-held energy Lambda (eq. 15), C_err (eq. 17) and T_sum, T_max (eqs. 24-25)
- ``jacobi``: the Jacobi eigen-decomposition of small symmetric SX matrices (the compiled C_err map's)
- ``sweep``: the joint-space grids of the C_err maps, locally or on Dask
- ``planar``: the planar 2-DoF model of 5.3.1: its parameters, URDF and C_err task
- ``cerr_metrics``: the numbers drawn from a C_err map (summary, singularities, projections)
- ``analyses``: the C_err map and parameter-variation planners, their params and the analysis record
- ``energy_compare``: the wheel-energy comparison of conventional and RNS planners
"""
