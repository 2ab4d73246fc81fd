"""Tool geometry: claw profiles from images, parametric shanks, tool meshes. No physics.

Everything is in metres, in the project's axes: x the travel direction, y lateral (0 on the
tool's centre plane), z up, with a built tool's share tip at the origin.
"""

from soilbin.geometry.meshes import describe_tool_mesh, load_tool_mesh, save_tool_mesh
from soilbin.geometry.shanks import (
    build_bioinspired_shank,
    build_conventional_shank,
    build_share,
    measure_rake_angle,
)

__all__ = [
    "build_bioinspired_shank",
    "build_conventional_shank",
    "build_share",
    "describe_tool_mesh",
    "load_tool_mesh",
    "measure_rake_angle",
    "save_tool_mesh",
]
