"""Contact laws, one per module, as small pure per-contact functions compiled by Numba.

Every function takes and returns scalars (vectors as three components) so the same code serves
the particle–particle and particle–geometry kernels and can later compile for CUDA.
"""
