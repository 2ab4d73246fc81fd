"""Scenario files (TOML) validated into typed models; SI units in every field.

A scenario has the tables ``[bed]`` (bin size, particles, the preparation protocol, and in
``[bed.soil]`` the soil's contact parameters — the bed is made of that soil, so a study's
replicate beds are keyed by the whole ``bed`` table), ``[tool]`` (which shank, depth, speed,
rake angle, the shank's dimensions and in ``[tool.share]`` the share's), ``[run]`` (engine
settings and outputs) and ``[analysis]`` (zones and thresholds). Every field has a default,
so ``soilbin run`` works on a scenario that names only what differs. Bad values raise
:class:`~soilbin.errors.InputError` naming the dotted field.
"""

from __future__ import annotations

import tomllib
from importlib import resources
from pathlib import Path
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from soilbin.errors import InputError
from soilbin.materials import SOIL, STEEL, TOOL_STEEL, Interaction, Material, MaterialTable


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class SoilConfig(_Model):
    """Soil particle material and its interactions (defaults: the paper's Table 3)."""

    particle_density: float = Field(2000.0, gt=0, description="kg/m³")
    shear_modulus: float = Field(1.0e6, gt=0, description="Pa")
    poisson_ratio: float = Field(0.4, ge=0, lt=0.5)
    yield_strength: float = Field(46574.0, gt=0, description="Pa")
    restitution: float = Field(0.208, gt=0, le=1)
    static_friction: float = Field(0.6, ge=0)
    rolling_friction: float = Field(0.29, ge=0)
    cohesion_energy_density: float = Field(11862.0, ge=0, description="J/m³")
    tool_restitution: float = Field(0.3, gt=0, le=1)
    tool_static_friction: float = Field(0.71, ge=0)
    tool_rolling_friction: float = Field(0.216, ge=0)
    adhesion_energy_density: float = Field(11489.0, ge=0, description="J/m³")
    damping_factor: float = Field(0.05, ge=0)
    stiffness_factor: float = Field(0.95, gt=0)
    cohesion_version: Literal["V1", "V2", "V2-half", "V2-elastic"] = Field(
        "V2", description="cohesion contact area (soilbin.engine.laws.cohesion); V2-elastic "
        "is cohesionless in effect while k π e² < 5 Y (docs/contact_models.md)",
    )  # fmt: skip
    rolling_model: Literal["A", "C"] = Field(
        "C", description="rolling friction: C (elastic–plastic spring, the default: see "
        "docs/contact_models.md, Calibration evidence) or A (EDEM's constant torque)",
    )  # fmt: skip
    rolling_damping: float = Field(
        0.3, ge=0, description="type C: damping ratio of the rolling dashpot (Ai et al. 2011)"
    )
    rolling_limiter: bool = Field(
        True, description="type A: the rolling torque never reverses ω within a step; false: "
        "EDEM's plain directional torque, which chatters at ω = 0",
    )  # fmt: skip
    tangential_model: Literal["linear", "mindlin"] = Field(
        "linear", description="tangential spring: stiffness factor × K1, or Mindlin from G, ν"
    )
    normal_dashpot: bool = Field(False, description="normal dashpot at the damping factor")
    friction_limit: Literal["repulsive", "net"] = Field(
        "repulsive", description="Coulomb and rolling limits from the repulsive normal force "
        "or from the net force after cohesion",
    )  # fmt: skip

    def contact_options(self):
        """The engine's :class:`~soilbin.engine.options.ContactOptions` for this soil."""
        from soilbin.engine.options import ContactOptions

        return ContactOptions(
            cohesion_version=self.cohesion_version,
            normal_dashpot=self.normal_dashpot,
            limits_use_net_force=self.friction_limit == "net",
            rolling_model=self.rolling_model,
            tangential_model=self.tangential_model,
            rolling_limiter=self.rolling_limiter,
            rolling_damping=self.rolling_damping,
        )

    def material_table(self) -> MaterialTable:
        """Materials ``soil`` (0) and ``steel`` (1) with both interactions."""
        soil = Material(SOIL, self.particle_density, self.shear_modulus, self.poisson_ratio,
                        self.yield_strength)  # fmt: skip
        return MaterialTable(
            [soil, TOOL_STEEL],
            {
                (SOIL, SOIL): Interaction(
                    self.restitution, self.static_friction, self.rolling_friction,
                    self.cohesion_energy_density, self.stiffness_factor, self.damping_factor,
                ),
                (SOIL, STEEL): Interaction(
                    self.tool_restitution, self.tool_static_friction, self.tool_rolling_friction,
                    self.adhesion_energy_density, self.stiffness_factor, self.damping_factor,
                ),
            },
        )  # fmt: skip


#: The direct protocol's fill height over the bed depth: a random fill at solid fraction 0.3
#: settles to about 0.41 of its height with type C rolling friction (0.55 with type A).
DIRECT_FILL_RATIO = 3.2

#: Where the soils shipped with soilbin lie in the package (:func:`packaged_soils`).
PACKAGED_SOILS = "data/soils"


class FillConfig(_Model):
    """How a container is filled and its packing prepared: particle size and the protocol.

    Protocols: ``tall-fill`` (the paper's: fill ``fill_height``, settle, trim to ``depth``,
    relax), ``surcharge`` (fill ``surcharge_fill_height``, settle, press a plate with
    ``surcharge_stress``, lift it, trim, relax) and ``direct`` (fill to about the depth, settle,
    trim, relax; looser, for quick tests).
    """

    depth: float = Field(0.25, gt=0, description="m, after trimming")
    particle_diameter: float = Field(0.008, gt=0, description="m, nominal")
    size_distribution: Literal["uniform", "normal"] = "normal"
    size_min: float = Field(0.95, gt=0)
    size_max: float = Field(1.05, gt=0)
    protocol: Literal["tall-fill", "surcharge", "direct"] = "tall-fill"
    fill_height: float = Field(0.9, gt=0, description="m, tall-fill protocol")
    surcharge_fill_height: float = Field(0.6, gt=0, description="m")
    surcharge_stress: float = Field(3750.0, ge=0, description="Pa")
    settle_max_time: float = Field(3.0, gt=0, description="s")
    relax_time: float = Field(0.2, ge=0, description="s: shortest relax after the trim")
    relax_max_time: float = Field(
        1.0, ge=0, description="s: longest relax, while the bed is not yet at rest"
    )
    rest_speed: float = Field(
        0.005, gt=0, description="m/s: the bed is at rest once 99 % of its particles are slower"
    )
    relax_drag: float = Field(
        20.0, ge=0, description="1/s: background drag while the trimmed bed relaxes (0: none); "
        "it only hastens the rest, the resting packing is the same",
    )  # fmt: skip
    fill_solid_fraction: float = Field(
        0.3, gt=0, le=0.37, description="of the random fill (random addition jams near 0.38)"
    )
    seed: int = 1

    @property
    def fill_top(self) -> float:
        """Height of the random fill above the container floor, m: ``fill_height``,
        ``surcharge_fill_height`` or, for ``direct``, ``DIRECT_FILL_RATIO`` × ``depth``."""
        return {"tall-fill": self.fill_height, "surcharge": self.surcharge_fill_height,
                "direct": DIRECT_FILL_RATIO * self.depth}[self.protocol]  # fmt: skip

    @property
    def fill_field(self) -> str:
        """The setting to raise for a fill that holds more soil (for messages): the fill's
        height, or for ``direct``, whose height follows ``depth``, its solid fraction."""
        return {"tall-fill": "fill_height", "surcharge": "surcharge_fill_height",
                "direct": "fill_solid_fraction"}[self.protocol]  # fmt: skip


class BedConfig(FillConfig):
    """The soil bin and how its bed is prepared (the fill fields: :class:`FillConfig`).

    The bed spans x ∈ [0, length], y ∈ [−width/2, width/2], z ∈ [−depth, 0] once prepared.
    """

    length: float = Field(2.0, gt=0, description="m")
    width: float = Field(0.8, gt=0, description="m")
    soil: SoilConfig = SoilConfig()

    @model_validator(mode="after")
    def _check(self):
        if self.size_min > self.size_max:
            raise InputError("bed.size_min", self.size_min, f"<= bed.size_max ({self.size_max})")
        if self.protocol == "tall-fill" and self.fill_height <= self.depth:
            raise InputError("bed.fill_height", self.fill_height, f"> bed.depth ({self.depth} m)")
        return self


class ShareConfig(_Model):
    """The cutting share's dimensions (defaults: the paper's Figure 4 L3, L4 and 10 mm)."""

    length: float = Field(0.165, gt=0, description="m, L3 along the share's top face")
    width: float = Field(0.040, gt=0, description="m, L4, lateral")
    thickness: float = Field(0.010, gt=0, description="m, normal to the share's faces")

    def share(self):
        """The :class:`~soilbin.geometry.shanks.Share` the tool builders take.

        Examples
        --------
        >>> ShareConfig(width=0.05).share()
        Share(length=0.165, width=0.05, thickness=0.01)
        """
        from soilbin.geometry.shanks import Share

        return Share(self.length, self.width, self.thickness)


#: The [tool] keys that shape a built shank; a mesh (``kind = "mesh"``) carries its own shape.
SHANK_DIMENSIONS = ("share", "shank_width", "shank_length", "shank_chord")


class ToolConfig(_Model):
    """The tool and its operating point.

    The built shanks' dimensions (``[tool.share]``, ``shank_width``, ``shank_length``,
    ``shank_chord``) are unset by default: the builders' defaults (the paper's) then apply.
    """

    kind: Literal["bioinspired", "conventional", "mesh"] = "bioinspired"
    mesh_file: str | None = Field(None, description="STL/OBJ/PLY, with kind = 'mesh'")
    mesh_units: Literal["m", "mm", "cm", "in"] = "m"
    profile: str | None = Field(None, description="profile.json for the bioinspired shank")
    rake_angle_deg: float = Field(35.0, gt=0, lt=90)
    depth: float = Field(0.224, gt=0, description="m, share tip below the surface")
    speed: float = Field(1.34, gt=0, description="m/s, along +x")
    scale: float = Field(1.0, gt=0, description="geometric scale of the built shank")
    share: ShareConfig | None = Field(
        None, description="[tool.share]; unset: the paper's (L3 165 mm, L4 40 mm, 10 mm thick)"
    )
    shank_width: float | None = Field(
        None, gt=0, description="m, L1; unset: 0.025 (bioinspired with a profile: its width_m)"
    )
    shank_length: float | None = Field(
        None, gt=0, description="m, height of the shank's top above the tip (bioinspired: above "
        "the claw tip, mid-nose); unset: 0.35 (with a profile: its length_m)",
    )  # fmt: skip
    shank_chord: float | None = Field(
        None, gt=0, description="m, L2 of the conventional shank; unset: 0.080"
    )

    @model_validator(mode="after")
    def _check(self):
        if self.kind == "mesh":
            if not self.mesh_file:
                raise InputError("tool.mesh_file", None, "a mesh file path when tool.kind = 'mesh'")
            for name in SHANK_DIMENSIONS:
                value = getattr(self, name)
                if value is not None:
                    if isinstance(value, ShareConfig):
                        value = value.model_dump(exclude_unset=True)
                    raise InputError(f"tool.{name}", value, "unset with tool.kind = 'mesh' "
                                     "(a mesh carries its own shape)")  # fmt: skip
        if self.kind == "bioinspired" and self.shank_chord is not None:
            raise InputError("tool.shank_chord", self.shank_chord, "unset with tool.kind = "
                             "'bioinspired' (the claw's chord follows its curve)")  # fmt: skip
        return self

    def shank_keywords(self) -> dict:
        """The keywords of the shank builder (:mod:`soilbin.geometry.shanks`) that these
        dimensions set; the unset ones are left to the builder's defaults.

        Examples
        --------
        >>> ToolConfig(kind="conventional", shank_chord=0.07).shank_keywords()
        {'shank_chord': 0.07}
        """
        out = {k: getattr(self, k) for k in SHANK_DIMENSIONS[1:] if getattr(self, k) is not None}
        if self.share is not None:
            out["share"] = self.share.share()
        return out


class RunConfig(_Model):
    """Engine settings and outputs of a run.

    ``skin``, ``neighbor_capacity`` and ``geometry_capacity`` are engine settings that do not
    change the physics: the capacities are unset by default (the engine's rows and slots then
    grow as the soil needs), a number fixes them (and an overflow stops the run naming them).
    """

    dt: float | None = Field(None, gt=0, description="s; default from the contact periods")
    threads: int | None = Field(None, ge=1)
    backend: Literal["cpu", "cuda"] = Field("cpu", description="engine: CPU cores or CUDA GPU")
    skin: float | None = Field(None, gt=0, description="m; default 0.15 particle diameters")
    neighbor_capacity: int | None = Field(
        None, ge=1, description="fixed neighbours j > i per particle; default: grows"
    )
    geometry_capacity: int | None = Field(
        None, ge=1, description="fixed geometry contacts per particle; default: grows"
    )
    freeze: bool = Field(
        False, description="far-field freezing in passes (soilbin.engine.freezing); off by "
        "default: it moves draft, furrow area and ridge height by 3-8 seed SDs "
        "(benchmarks/RESULTS.md)",
    )  # fmt: skip
    freeze_wake_distance: float = Field(
        0.15, ge=0, description="m around the tool's bounding box where soil moves"
    )
    freeze_wake_speed: float = Field(
        0.005, gt=0, description="m/s: frozen soil touched by soil this fast wakes"
    )
    freeze_sleep_speed: float | None = Field(
        0.0005, gt=0, description="m/s: soil away from the tool slower than this for "
        "freeze_sleep_time freezes again (unset: never)",
    )  # fmt: skip
    freeze_sleep_time: float = Field(0.05, gt=0, description="s")
    start_clearance: float = Field(0.05, ge=0, description="m between tool and bed at start")
    snapshot_interval: float = Field(0.1, gt=0, description="s")
    paraview: bool = True
    checkpoint_interval: float = Field(0.25, gt=0, description="s of simulated time")

    def engine_settings(self) -> dict:
        """The :func:`~soilbin.engine.backend.make_simulation` keywords these settings give
        (:class:`~soilbin.engine.simulation.Simulation`'s, and ``backend`` unless it is "cpu").

        Examples
        --------
        >>> RunConfig(threads=1, neighbor_capacity=60).engine_settings()
        {'threads': 1, 'neighbor_capacity': 60}
        >>> RunConfig(backend="cuda").engine_settings()
        {'backend': 'cuda'}
        """
        keys = ("threads", "skin", "neighbor_capacity", "geometry_capacity")
        out = {k: getattr(self, k) for k in keys if getattr(self, k) is not None}
        if self.backend != "cpu":
            out["backend"] = self.backend
        return out


class AnalysisConfig(_Model):
    """Where and how the pass is measured (x measured from the bed's start; SI units).

    The analysis zone (the paper's Figure 8) spans ``zone_length`` along travel, the bin's
    width, and ``layers`` disturbance layers of ``layer_depth`` below the surface (0–75,
    75–150, 150–225 mm by default), cut at the bin floor; its box is also where the bulk
    density is measured, unless ``density_box`` gives another.
    """

    zone_start: float | None = Field(None, description="m; default: the middle of the bed")
    zone_length: float = Field(0.6, gt=0, description="m, the lattice cells' length")
    draft_start: float | None = Field(None, description="m of tool travel; default: automatic")
    draft_end: float | None = Field(None, description="m")
    draft_window: float | None = Field(
        None, gt=0, description="m of travel between the steady-state detector's candidate "
        "starts; default 10 particle diameters (at least 0.05 m)",
    )  # fmt: skip
    draft_min_length: float = Field(
        0.3, ge=0, description="m: shortest collection window a steady draft is reported over"
    )
    gradient_threshold: float | None = Field(None, gt=0)
    furrow_profile: str | None = Field(
        None, description="pin-profiler CSV (as `soilbin field profile` reads): the furrow "
        "threshold is chosen by the least cumulative deviation from its failure boundary",
    )  # fmt: skip
    failure_displacement_radii: float = Field(
        1.0, gt=0, description="nominal radii a particle must move to count in the failure "
        "zone (failure_zone_area; soilbin.analysis.failure_zone)",
    )  # fmt: skip
    layer_depth: float = Field(0.075, gt=0, description="m per disturbance layer")
    layers: int = Field(3, ge=1, description="disturbance layers below the surface")
    disturbed_by: Literal["end", "peak"] = Field(
        "end", description="'end': speed when the tool stops (the paper's rule); 'peak': the "
        "largest speed during the pass",
    )  # fmt: skip
    speed_threshold: float | None = Field(
        None, gt=0, description="m/s; default: the largest background speed in the zone"
    )
    density_box: tuple[float, float, float, float, float, float] | None = Field(
        None, description="x_min, x_max, y_min, y_max, z_min, z_max (m); default: the zone"
    )


class Scenario(_Model):
    """A whole soil-bin run."""

    name: str = "run"
    bed: BedConfig = BedConfig()
    tool: ToolConfig = ToolConfig()
    run: RunConfig = RunConfig()
    analysis: AnalysisConfig = AnalysisConfig()

    @model_validator(mode="after")
    def _check(self):
        if self.tool.depth > self.bed.depth:
            raise InputError("tool.depth", self.tool.depth, f"<= bed.depth ({self.bed.depth} m)")
        return self


def parse_scenario(data: dict, source: str = "scenario", base_dir: str | Path = ".") -> Scenario:
    """Validate a scenario dict, its ``bed.soil_file`` included (:func:`include_soil_file`,
    a path relative to *base_dir*); raise :class:`InputError` naming the first bad field.

    Examples
    --------
    >>> parse_scenario({"tool": {"depth": 0.1}}).tool.depth
    0.1
    >>> parse_scenario({"bed": {"soil_file": "paper_cohesive"}}).bed.soil.rolling_friction
    0.02
    >>> parse_scenario({"tool": {"rake_angle_deg": 95}})
    Traceback (most recent call last):
    ...
    soilbin.errors.InputError: tool.rake_angle_deg = 95 is not allowed: must be less than 90
    """
    return validate(Scenario, include_soil_file(data, base_dir), source)


def validate(model: type[BaseModel], data: dict, prefix: str = "", nested: bool = True):
    """Validate *data* into *model*; the first bad field becomes an :class:`InputError` whose
    name is the dotted path — after *prefix* when *nested* (a table of a scenario, such as
    ``bed``); otherwise *prefix* only names an error of the whole model.

    Examples
    --------
    >>> validate(BedConfig, {"depth": 0.15}, "bed").depth
    0.15
    """
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        err = exc.errors()[0]
        original = err.get("ctx", {}).get("error")
        if isinstance(original, InputError):
            raise InputError(original.field, original.value, original.allowed) from None
        path = [str(p) for p in err["loc"]]
        if prefix and nested and model is not Scenario:
            path = [prefix, *path]
        field = ".".join(path) or prefix or "input"
        value = err.get("input")
        if isinstance(value, dict):
            value = "{...}"
        allowed = err["msg"].removeprefix("Input should be ")
        if err["type"] == "extra_forbidden":
            allowed = "a known field (not an extra one)"
        raise InputError(field, value, allowed) from None


def read_toml(path: str | Path, field: str = "scenario") -> dict:
    """The tables of a TOML file; a missing or malformed file is an :class:`InputError`
    naming *field*.

    Examples
    --------
    >>> read_toml("x.toml", "study")
    Traceback (most recent call last):
    ...
    soilbin.errors.InputError: study = 'x.toml' is not allowed: must be an existing TOML file
    """
    path = Path(path)
    if not path.is_file():
        raise InputError(field, str(path), "an existing TOML file")
    try:
        return tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise InputError(field, str(path), f"valid TOML ({exc})") from None


def load_scenario(path: str | Path, overrides=()) -> Scenario:
    """Read and validate a scenario TOML file, with ``KEY=VALUE`` *overrides* applied first
    (see :func:`apply_overrides`) and a ``bed.soil_file`` included
    (:func:`include_soil_file`, relative to the scenario's folder)."""
    data = apply_overrides(read_toml(path), overrides)
    return parse_scenario(data, str(path), Path(path).parent)


def packaged_soils() -> list[str]:
    """Names of the soils shipped with soilbin (``soilbin/data/soils/NAME.toml``), which a
    scenario includes with ``bed.soil_file = "NAME"``.

    Examples
    --------
    >>> "paper_cohesive" in packaged_soils()
    True
    """
    folder = resources.files("soilbin").joinpath(PACKAGED_SOILS)
    return sorted(f.name[: -len(".toml")] for f in folder.iterdir() if f.name.endswith(".toml"))


def include_soil_file(data: dict, base_dir: str | Path = ".") -> dict:
    """*data* with its ``bed.soil_file`` read into ``bed.soil``: a TOML file holding a
    ``[bed.soil]`` table (such as the ``soil.toml`` ``soilbin calibrate`` writes), its path
    relative to *base_dir*, or the name of a soil shipped with soilbin
    (:func:`packaged_soils`; a file of that name in *base_dir* wins). Keys the scenario gives
    in its own ``[bed.soil]`` win over the included ones.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> _ = (d / "soil.toml").write_text("[bed.soil]\\nyield_strength = 40000.0\\n")
    >>> include_soil_file({"bed": {"soil_file": "soil.toml"}}, d)
    {'bed': {'soil': {'yield_strength': 40000.0}}}
    >>> soil = include_soil_file({"bed": {"soil_file": "paper_cohesive"}})["bed"]["soil"]
    >>> soil["cohesion_energy_density"], soil["rolling_friction"]
    (2000.0, 0.02)
    """
    bed = data.get("bed")
    if not isinstance(bed, dict) or "soil_file" not in bed:
        return data
    bed = dict(bed)
    name = str(bed.pop("soil_file"))
    file = Path(base_dir) / name
    if not file.is_file() and name in packaged_soils():
        text = resources.files("soilbin").joinpath(f"{PACKAGED_SOILS}/{name}.toml").read_text()
        included = tomllib.loads(text)
    elif not file.is_file():
        shipped = ", ".join(repr(n) for n in packaged_soils())
        allowed = f"a TOML file relative to {Path(base_dir)} or a soil shipped with soilbin: "
        raise InputError("bed.soil_file", name, allowed + shipped)
    else:
        included = read_toml(file, "bed.soil_file")
    soil = included.get("bed", {}).get("soil") if isinstance(included.get("bed"), dict) else None
    if not isinstance(soil, dict):
        raise InputError("bed.soil_file", name, "a TOML file with a [bed.soil] table")
    bed["soil"] = {**soil, **bed.get("soil", {})}
    return {**data, "bed": bed}


def parse_override(text: str) -> tuple[list[str], object]:
    """Split ``a.b.c=VALUE`` into its dotted key and its value: a TOML value (number, bool,
    string, array) where it reads as one, ``none`` (or ``null``) for unset, else the string.

    Examples
    --------
    >>> parse_override("run.neighbor_capacity=60")
    (['run', 'neighbor_capacity'], 60)
    >>> parse_override("tool.kind=conventional")
    (['tool', 'kind'], 'conventional')
    >>> parse_override("analysis.gradient_threshold=none")
    (['analysis', 'gradient_threshold'], None)
    """
    key, sep, raw = text.partition("=")
    path = [part.strip() for part in key.split(".")]
    if not sep or not all(path):
        raise InputError("--set", text, "KEY=VALUE with a dotted KEY such as run.threads=1")
    raw = raw.strip()
    if raw.lower() in ("none", "null"):
        return path, None
    try:
        return path, tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        return path, raw


def parent_table(data: dict, path: list[str], field: str, given: object) -> dict:
    """The table of the nested *data* that holds the last key of the dotted *path*; missing
    tables on the way are created. A key on the way that holds a value is refused, as *field*
    = *given*.

    Examples
    --------
    >>> data = {"tool": {"depth": 0.2}}
    >>> parent_table(data, ["run", "threads"], "--set", "run.threads=1")["threads"] = 1
    >>> data
    {'tool': {'depth': 0.2}, 'run': {'threads': 1}}
    >>> parent_table(data, ["tool", "depth", "x"], "--set", "tool.depth.x=1")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    soilbin.errors.InputError: --set = 'tool.depth.x=1' is not allowed: ... (depth is a value)
    """
    node = data
    for part in path[:-1]:
        child = node.setdefault(part, {})
        if not isinstance(child, dict):
            raise InputError(field, given, f"a key inside a table ({part} is a value)")
        node = child
    return node


def apply_overrides(data: dict, overrides) -> dict:
    """A copy of the nested *data* with every ``KEY=VALUE`` of *overrides* set (a value of
    ``none`` removes the key, so its default applies); the result is validated by the caller.

    Examples
    --------
    >>> apply_overrides({"tool": {"depth": 0.2}}, ["tool.depth=0.1", "run.threads=1"])
    {'tool': {'depth': 0.1}, 'run': {'threads': 1}}
    """
    import copy

    out = copy.deepcopy(data)
    for text in overrides:
        path, value = parse_override(text)
        node = parent_table(out, path, "--set", text)
        if value is None:
            node.pop(path[-1], None)
        else:
            node[path[-1]] = value
    return out


def dump_toml(data: dict) -> str:
    """TOML text of a nested dict of scalars and lists (None values are left out).

    Examples
    --------
    >>> print(dump_toml({"name": "a", "tool": {"depth": 0.2, "file": None}}))
    name = "a"
    <BLANKLINE>
    [tool]
    depth = 0.2
    <BLANKLINE>
    """

    def scalar(v):
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, str):
            return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
        if isinstance(v, (list, tuple)):
            return "[" + ", ".join(scalar(x) for x in v) + "]"
        return repr(v)

    def table(d, prefix, out):
        for k, v in d.items():
            if v is not None and not isinstance(v, dict):
                out.append(f"{k} = {scalar(v)}")
        for k, v in d.items():
            if isinstance(v, dict):
                name = f"{prefix}.{k}" if prefix else k
                out.append("")
                out.append(f"[{name}]")
                table(v, name, out)

    lines: list[str] = []
    table(data, "", lines)
    return "\n".join(lines) + "\n"


def dump_scenario(scenario: Scenario) -> str:
    """TOML text that :func:`load_scenario` reads back into the same scenario."""
    return dump_toml(scenario.model_dump())


# -- the virtual tests' scenarios: the lifting cylinder and the packing test ----------------

#: Smallest container side, in particle diameters: the control volume (the middle half) then
#: starts three diameters from the side walls.
MIN_WIDTH_IN_DIAMETERS = 12.0


class PackingTestConfig(FillConfig):
    """Container and preparation protocol of the packing test (SI units).

    Defaults: a 0.2 × 0.2 m container of 8 mm particles trimmed to the bin's 0.25 m depth after
    the paper's 0.9 m tall fill, with frictionless walls: it then packs as the paper's 2.0 × 0.8
    m bin does (within 0.7 % for two soils, benchmarks/CALIBRATION.md section 5), while with
    the soil-tool contact on its walls it packs up to 9 % looser.
    """

    container_length: float = Field(0.2, gt=0, description="m")
    container_width: float = Field(0.2, gt=0, description="m")
    wall_contact: Literal["frictionless", "tool"] = Field(
        "frictionless", description="'frictionless': walls (and a surcharge plate) without "
        "friction, rolling resistance or adhesion, which carry none of the fill's weight, so "
        "that the container packs as the middle of a soil bin; 'tool': the [soil] table's "
        "soil-tool contact, so that the walls hold part of the fill up as a small container's do",
    )  # fmt: skip

    @model_validator(mode="after")
    def _check(self):
        smallest = MIN_WIDTH_IN_DIAMETERS * self.particle_diameter
        for name in ("container_length", "container_width"):
            if getattr(self, name) < smallest:
                raise InputError(
                    f"test.{name}",
                    getattr(self, name),
                    f">= {MIN_WIDTH_IN_DIAMETERS:g} particle diameters ({smallest:.4g} m) so "
                    "that the side walls do not bias the control volume",
                )
        try:
            self.bed_config()
        except ValidationError as exc:
            original = exc.errors()[0].get("ctx", {}).get("error")
            if isinstance(original, InputError):
                name = original.field.replace("bed.", "test.", 1)
                raise InputError(name, original.value, original.allowed) from None
            raise
        return self

    def bed_config(self) -> BedConfig:
        """The :class:`~soilbin.config.BedConfig` of this container (same protocol options).

        Examples
        --------
        >>> PackingTestConfig().bed_config().length
        0.2
        """
        fill = self.model_dump(include=set(FillConfig.model_fields))
        return BedConfig(length=self.container_length, width=self.container_width, **fill)


class PackingScenario(_Model):
    """A packing-density scenario: the soil and the test."""

    name: str = "packing"
    soil: SoilConfig = SoilConfig()
    test: PackingTestConfig = PackingTestConfig()


class ReposeTestConfig(_Model):
    """Geometry and protocol of the lifting-cylinder test (SI units; defaults: the paper's)."""

    pipe_inner_diameter: float = Field(0.09, gt=0, description="m")
    pipe_height: float = Field(0.25, gt=0, description="m")
    fill_height: float = Field(0.15, gt=0, description="m of loose soil in the pipe")
    lift_speed: float = Field(0.0367, gt=0, description="m/s")
    cap_inner_diameter: float = Field(0.10, gt=0, description="m")
    cap_depth: float = Field(0.028, gt=0, description="m")
    particle_diameter: float = Field(0.008, gt=0, description="m, nominal")
    size_distribution: str = Field("normal", pattern="^(uniform|normal)$")
    size_min: float = Field(0.95, gt=0)
    size_max: float = Field(1.05, gt=0)
    fill_solid_fraction: float = Field(0.3, gt=0, le=0.36)
    fill_mode: Literal["trimmed", "loose"] = "loose"
    loose_solid_fraction: float = Field(
        0.55, gt=0, lt=0.74, description="of the loose column the 'loose' fill makes"
    )
    loose_drag: float = Field(
        98.1, ge=0, description="1/s of background drag while the loose fill settles"
    )
    settle_max_time: float = Field(1.5, gt=0, description="s")
    rest_max_time: float = Field(3.0, gt=0, description="s after the pipe is clear")
    rest_min_time: float = Field(0.5, ge=0, description="s after the pipe is clear")
    rest_speed: float = Field(0.005, gt=0, description="m/s: at rest below this 95th pct speed")
    central_radius: float | None = Field(None, gt=0, description="m; default one particle diameter")
    cone_r2: float = Field(0.95, gt=0, le=1)
    seed: int = 1

    @model_validator(mode="after")
    def _check(self):
        if self.size_min > self.size_max:
            raise InputError("test.size_min", self.size_min, f"<= test.size_max ({self.size_max})")
        if self.cap_inner_diameter <= self.pipe_inner_diameter:
            raise InputError(
                "test.cap_inner_diameter",
                self.cap_inner_diameter,
                f"> test.pipe_inner_diameter ({self.pipe_inner_diameter} m)",
            )
        if self.fill_height >= self.pipe_height:
            raise InputError(
                "test.fill_height", self.fill_height, f"< test.pipe_height ({self.pipe_height} m)"
            )
        if self.pipe_inner_diameter < 3 * self.particle_diameter * self.size_max:
            raise InputError(
                "test.particle_diameter",
                self.particle_diameter,
                "at most a third of test.pipe_inner_diameter",
            )
        return self


class ReposeScenario(_Model):
    """A lifting-cylinder scenario: the soil and the test."""

    name: str = "repose"
    soil: SoilConfig = SoilConfig()
    test: ReposeTestConfig = ReposeTestConfig()


def parse_model(model: type[BaseModel], data: dict, source: str = "scenario"):
    """Validate *data* into *model*; raise :class:`InputError` naming the first bad field
    (:func:`soilbin.config.validate`; *source* names a model-level error).

    Examples
    --------
    >>> parse_model(ReposeScenario, {"test": {"lift_speed": 0.05}}).test.lift_speed
    0.05
    >>> parse_model(ReposeScenario, {"test": {"lift_speed": -1}})
    Traceback (most recent call last):
    ...
    soilbin.errors.InputError: test.lift_speed = -1 is not allowed: must be greater than 0
    """
    return validate(model, data, source, nested=False)


def load_model_file(model: type[BaseModel], path: str | Path, overrides=()):
    """Read a TOML file, set its ``KEY=VALUE`` *overrides* (``--set``;
    :func:`soilbin.config.apply_overrides`) and validate it into *model* (see
    :func:`parse_model`)."""
    from soilbin.config import apply_overrides

    return parse_model(model, apply_overrides(read_toml(path), overrides), str(path))
