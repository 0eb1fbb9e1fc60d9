"""Settings of the physics scene: the objects on the table, the bin, the physics rate."""

from __future__ import annotations

from dataclasses import dataclass

from app.errors import ConfigError


@dataclass(frozen=True)
class ObjectSpec:
    """One graspable object resting on the table (W).

    name: its name in the scene and on the page ("red_cube").
    shape: ``box`` (a cube of edge ``size_m``) or ``cylinder`` (diameter and height
        ``size_m``, standing on its base).
    size_m: edge / diameter in [m].
    rgba: colour, 4 floats in [0, 1].
    mass_kg: mass in [kg].
    """

    name: str
    shape: str
    size_m: float
    rgba: tuple[float, float, float, float]
    mass_kg: float = 0.05

    def __post_init__(self) -> None:
        if self.shape not in ("box", "cylinder"):
            raise ConfigError(f"object {self.name!r}: shape must be 'box' or 'cylinder', "
                              f"got {self.shape!r}")
        if not 0.01 <= self.size_m <= 0.07:
            raise ConfigError(f"object {self.name!r}: size_m {self.size_m} [m] is outside "
                              "0.01…0.07 m (the open gripper spans about 0.079 m)")


DEFAULT_OBJECTS = (
    ObjectSpec("red_cube", "box", 0.045, (0.85, 0.12, 0.10, 1.0)),
    ObjectSpec("green_cube", "box", 0.040, (0.15, 0.70, 0.25, 1.0)),
    ObjectSpec("blue_cube", "box", 0.050, (0.15, 0.30, 0.85, 1.0)),
    ObjectSpec("yellow_cylinder", "cylinder", 0.045, (0.95, 0.80, 0.15, 1.0)),
)


@dataclass(frozen=True)
class SceneConfig:
    """The scene on W.

    objects: the graspable objects; the first is the task's object ("put the red cube in
        the bin").
    bin_size_m: inner edge of the square bin in [m]; bin_wall_m: its wall height [m].
    table_thickness_m: the table top's thickness below W [m].
    edge_margin_m: objects and the bin are placed at least this far inside W's edges [m].
    min_gap_m: least distance between object centres and from the bin's walls [m].
    max_yaw_rad: objects are turned about W's normal by at most this, either way [rad].
    timestep_s: the physics step [s] (0.002: 500 Hz).
    seed: the first episode's random seed (every reset draws new poses from it).
    """

    objects: tuple[ObjectSpec, ...] = DEFAULT_OBJECTS
    bin_size_m: float = 0.14
    bin_wall_m: float = 0.025
    table_thickness_m: float = 0.04
    edge_margin_m: float = 0.07
    min_gap_m: float = 0.09
    max_yaw_rad: float = 0.35
    timestep_s: float = 0.002
    seed: int = 0

    def __post_init__(self) -> None:
        if not self.objects:
            raise ConfigError("the scene needs at least one object")
        names = [o.name for o in self.objects]
        if len(set(names)) != len(names):
            raise ConfigError(f"object names must differ, got {names}")
        if not 0.0005 <= self.timestep_s <= 0.002:
            raise ConfigError(f"timestep_s {self.timestep_s} [s] must lie in 0.0005…0.002 "
                              "(the physics runs at 500 Hz or faster)")

    @property
    def task_object(self) -> str:
        """The object the task asks to put in the bin."""
        return self.objects[0].name

    @property
    def task(self) -> str:
        """The task in words."""
        return f"put the {self.task_object.replace('_', ' ')} in the bin"
