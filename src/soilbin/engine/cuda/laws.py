"""The CPU backend's contact laws and geometry helpers, compiled for the device.

Nothing here is rewritten: each device function is ``cuda.jit(device=True)`` applied to the
Python function behind the CPU's Numba dispatcher (``.py_func``). The laws call one another
(``soil_contact`` calls ``hscm_normal_force``, ``linear_cohesion_force`` and
``tangential_force``; the integrator's kick calls ``apply_rolling_resistance``): before
compiling a function, :func:`device` rebinds each CPU dispatcher it calls to that dispatcher's
own device version, built the same way (dependencies first, each built once), so a device
function never calls CPU code, on a GPU or in the simulator.
``benchmarks/cuda_compile_check.py`` compiles every kernel, and so every law, to PTX.
"""

from __future__ import annotations

import types

from numba import cuda

from soilbin.engine.geometry_kernels import (
    _apply_face_priority,
    _gather_candidates,
    _grid_cell,
    _near_walls,
    _particle_contacts,
    _triangle_within,
    closest_point_on_triangle,
)
from soilbin.engine.laws.contact import soil_contact
from soilbin.engine.laws.kinematics import contact_velocity, rolling_stiffness, torque_arm
from soilbin.engine.laws.rolling import (
    apply_rolling_resistance,
    rolling_damping_torque,
    rolling_inertia,
    rolling_spring_torque,
)

_built: dict = {}


def _is_dispatcher(obj) -> bool:
    return hasattr(obj, "py_func") and hasattr(obj, "targetoptions")


def device(fn):
    """The device function compiled from a CPU dispatcher's Python function (or from a plain
    function, where Numba's JIT is disabled), with the dispatchers it calls rebound to their
    device versions; each is inlined into its callers."""
    py = getattr(fn, "py_func", fn)
    if py in _built:
        return _built[py]
    calls = {name: py.__globals__[name] for name in py.__code__.co_names
             if _is_dispatcher(py.__globals__.get(name))}  # fmt: skip
    if calls:
        scope = dict(py.__globals__)
        scope.update({name: device(obj) for name, obj in calls.items()})
        py_rebound = types.FunctionType(py.__code__, scope, py.__name__, py.__defaults__,
                                        py.__closure__)  # fmt: skip
        py_rebound.__module__ = py.__module__
        py_rebound.__doc__ = py.__doc__
    else:
        py_rebound = py
    out = cuda.jit(device=True, inline="always")(py_rebound)
    _built[py] = out
    return out


d_soil_contact = device(soil_contact)
d_torque_arm = device(torque_arm)
d_contact_velocity = device(contact_velocity)
d_rolling_stiffness = device(rolling_stiffness)
d_rolling_spring_torque = device(rolling_spring_torque)
d_rolling_damping_torque = device(rolling_damping_torque)
d_rolling_inertia = device(rolling_inertia)
d_apply_rolling_resistance = device(apply_rolling_resistance)
d_closest_point_on_triangle = device(closest_point_on_triangle)
d_gather_candidates = device(_gather_candidates)
d_apply_face_priority = device(_apply_face_priority)
d_particle_contacts = device(_particle_contacts)
d_near_walls = device(_near_walls)
d_grid_cell = device(_grid_cell)
d_triangle_within = device(_triangle_within)
