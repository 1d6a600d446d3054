"""Stage's ``ranger`` model and its ``sensor`` children (sonar, IR, laser).

Configuration follows ``libstage/model_ranger.cc``: each sensor has a pose on the ranger, a
size, a field of view, a range ``[min max]``, a number of samples and noise
``[range_const range_prop angular]``. zenstage adds two sensor properties:

- ``lookup [ d0 v0 n0  d1 v1 n1 ... ]`` (Webots' ``lookupTable``): distance (m) -> raw value,
  linearly interpolated, Gaussian noise of std ``n * value``; beyond the table the last value.
- ``reduce "nearest" | "mean" | "first"``: how several samples of one sensor become its one
  reading. Default ``nearest`` (a sonar cone) without a lookup table, ``mean`` with one
  (Webots' infra-red rule). Stage itself publishes the first sample only.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..worldfile import Entity, WorldFileError
from .model import Model

#: Stage's sensor defaults (model_ranger.cc): fov in radians.
SENSOR_DEFAULT_SIZE = (0.02, 0.02, 0.02)
SENSOR_DEFAULT_RANGE = (0.0, 5.0)
SENSOR_DEFAULT_FOV = 0.1
SENSOR_DEFAULT_COLOR = (0.0, 0.0, 1.0, 0.15)
REDUCTIONS = ("nearest", "mean", "first")


@dataclass
class Sensor:
    """One transducer of a ranger, in the ranger's frame."""

    pose: tuple[float, float, float, float]
    size: tuple[float, float, float]
    fov: float
    range_min: float
    range_max: float
    samples: int
    noise: tuple[float, float, float]
    color: tuple[float, float, float, float]
    lookup: np.ndarray | None = None  # (K, 3): distance, value, relative noise
    reduce: str = "nearest"


def load_sensor(e: Entity) -> Sensor:
    pose = e.read_tuple("pose", "llla", (0.0, 0.0, 0.0, 0.0))
    size = e.read_tuple("size", "lll", SENSOR_DEFAULT_SIZE)
    fov = e.read_angle("fov", SENSOR_DEFAULT_FOV)
    rmin, rmax = e.read_tuple("range", "ll", SENSOR_DEFAULT_RANGE)
    if not 0 <= rmin <= rmax or rmax <= 0:
        raise WorldFileError(
            e.where("range"), "range must be [min max] with 0 <= min <= max, max > 0"
        )
    samples = e.read_int("samples", 1)
    if samples < 1:
        raise WorldFileError(e.where("samples"), f"samples must be at least 1, got {samples}")
    noise = e.read_tuple("noise", "lff", (0.0, 0.0, 0.0))
    color = e.read_tuple("color_rgba", "ffff", SENSOR_DEFAULT_COLOR)
    e.touch("color")
    lookup = None
    if e.has("lookup"):
        vals = e.read_numbers("lookup")
        if len(vals) < 6 or len(vals) % 3:
            raise WorldFileError(
                e.where("lookup"),
                "lookup needs triples [distance value noise ...], at least two; "
                f"got {len(vals)} numbers",
            )
        lookup = np.array(vals, dtype=float).reshape(-1, 3)
        if np.any(np.diff(lookup[:, 0]) <= 0):
            raise WorldFileError(e.where("lookup"), "lookup distances must increase strictly")
    reduce = e.read_string("reduce", "mean" if lookup is not None else "nearest")
    if reduce not in REDUCTIONS:
        raise WorldFileError(
            e.where("reduce"), f'reduce must be "nearest", "mean" or "first", got "{reduce}"'
        )
    return Sensor(pose, size, fov, rmin, rmax, samples, noise, color, lookup, reduce)


@dataclass
class RangerModel(Model):
    sensors: list[Sensor] = field(default_factory=list)


def load_ranger(e: Entity, m: RangerModel) -> None:
    for c in e.children:
        if c.kind == "sensor":
            m.sensors.append(load_sensor(c))
