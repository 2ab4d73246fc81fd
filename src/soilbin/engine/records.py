"""The records the CPU kernels take: named tuples of the arrays and switches they work on,
so that a kernel's signature says what it reads and writes instead of listing dozens of arrays.
Numba compiles a named tuple's fields as it does separate arguments (no cost at run time).

:class:`SoilArrays` and :class:`LawChoices` are shared by the particle–particle kernel
(:mod:`soilbin.engine.contacts`) and the particle–geometry one
(:mod:`soilbin.engine.geometry_kernels`), which adds its own records of the geometries.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


class SoilArrays(NamedTuple):
    """The particle arrays a geometry contact reads and adds to (engine order, SI units)."""

    active: np.ndarray  #: (N,) bool: False for a frozen particle (skipped)
    position: np.ndarray  #: (N, 3) m
    velocity: np.ndarray  #: (N, 3) m/s
    angular_velocity: np.ndarray  #: (N, 3) rad/s
    radius: np.ndarray  #: (N,) m
    mass: np.ndarray  #: (N,) kg
    material: np.ndarray  #: (N,) material index
    force: np.ndarray  #: (N, 3) N, added to
    torque: np.ndarray  #: (N, 3) N·m, added to
    rolling: np.ndarray  #: (N,) N·m: type A rolling-torque magnitude, added to


class PairList(NamedTuple):
    """The half neighbour list in CSR form with its contact history
    (:class:`~soilbin.engine.neighbors.NeighborList`)."""

    start: np.ndarray  #: (N + 1,) first entry of each particle's row
    owner: np.ndarray  #: (E,) the particle whose row each entry is in
    neighbor: np.ndarray  #: (E,) the other particle
    delta0: np.ndarray  #: (E,) m: plastic overlap
    spring: np.ndarray  #: (E, W): tangential spring (m) and type C rolling moment (N·m)
    row_live: np.ndarray  #: (N,) bool: False for a frozen particle with only frozen neighbours


class PackedLaw(NamedTuple):
    """The contact law's parameters packed for the pair kernel."""

    parameters: np.ndarray  #: (Q, M·M): parameter q of material pair a·M + b
    n_materials: int  #: M
    uniform: int  #: the one pair type of every particle pair, or −1


class LawChoices(NamedTuple):
    """The switchable points of the contact model (:class:`~soilbin.engine.ContactOptions`)."""

    cohesion_code: int
    normal_dashpot: bool
    net_force_limits: bool
    tangential_mindlin: bool
    rolling_spring: bool
    rolling_damping: float


def law_choices(options) -> LawChoices:
    """The :class:`LawChoices` of a :class:`~soilbin.engine.ContactOptions`.

    Examples
    --------
    >>> from soilbin.engine import ContactOptions
    >>> law_choices(ContactOptions()).rolling_spring
    True
    """
    return LawChoices(options.cohesion_code, options.normal_dashpot, options.limits_use_net_force,
                      options.tangential_mindlin, options.rolling_spring,
                      options.rolling_damping)  # fmt: skip


def soil_arrays(p: dict) -> SoilArrays:
    """The :class:`SoilArrays` of the simulation's particle arrays *p* (views, not copies)."""
    return SoilArrays(p["active"], p["position"], p["velocity"], p["angular_velocity"],
                      p["radius"], p["mass"], p["material"], p["force"], p["torque"],
                      p["rolling"])  # fmt: skip
