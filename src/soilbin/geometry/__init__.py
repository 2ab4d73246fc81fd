"""Tool geometry: claw profiles from images, parametric shanks, tool meshes. No physics.

Everything is in metres, in the project's axes: x the travel direction, y lateral (0 on the
tool's centre plane), z up, with a built tool's share tip at the origin.
"""

from soilbin.geometry.meshes import describe_tool_mesh, load_tool_mesh, save_tool_mesh
from soilbin.geometry.shanks import (
    PAPER_SHARE,
    Share,
    build_bioinspired_shank,
    build_conventional_shank,
    build_share,
    measure_rake_angle,
)

_LAZY = {  # these pull in scikit-image or matplotlib, so load them only when asked for
    "draw_synthetic_claw": "soilbin.geometry.images",
    "extract_claw_profile": "soilbin.geometry.profile",
    "write_profile_outputs": "soilbin.geometry.profile",
    "plot_shank_side_profiles": "soilbin.geometry.figures",
}

__all__ = [
    "PAPER_SHARE",
    "Share",
    "build_bioinspired_shank",
    "build_conventional_shank",
    "build_share",
    "describe_tool_mesh",
    "draw_synthetic_claw",
    "extract_claw_profile",
    "load_tool_mesh",
    "measure_rake_angle",
    "plot_shank_side_profiles",
    "save_tool_mesh",
    "write_profile_outputs",
]


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'soilbin.geometry' has no attribute {name!r}")
