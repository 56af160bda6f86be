"""Numerical guards shared by the physics code.

``DIV_GUARD`` keeps a denominator that can be exactly zero (a norm, a singular value, a
spectral gap) from producing inf or NaN; it is far below any physical value, so it never
changes a result where the denominator is meaningful.
"""

DIV_GUARD = 1e-300  # smallest denominator of a guarded division
