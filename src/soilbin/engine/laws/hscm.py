"""Hysteretic spring contact model (Walton & Braun 1986), normal direction.

K1 = 5 R* min(Y_i, Y_j) loading, K2 = K1 / e² unloading. The plastic overlap δ0 is contact
history. See docs/contact_models.md, "HSCM normal force".
"""

from numba import njit


@njit(cache=True, inline="always")
def hscm_normal_force(delta, delta0, k1, k2):
    """Elastic-plastic normal force of one contact.

    Parameters
    ----------
    delta : float
        Current overlap δ, m (> 0 in contact).
    delta0 : float
        Plastic overlap δ0 carried from the previous step, m.
    k1, k2 : float
        Loading and unloading stiffness, N/m (k2 ≥ k1).

    Returns
    -------
    force : float
        Repulsive elastic force, N (≥ 0).
    delta0 : float
        Updated plastic overlap, m.
    k_active : float
        Stiffness of the branch in use (k1 on the virgin loading line, else k2), N/m.

    Examples
    --------
    >>> hscm_normal_force(1e-4, 0.0, 466.0, 10765.0)[0]  # virgin loading: K1 δ
    0.0466
    """
    force = k2 * (delta - delta0) if delta > delta0 else 0.0
    if force >= k1 * delta:
        return k1 * delta, delta * (1.0 - k1 / k2), k1
    return force, delta0, k2
