"""The table of model kinds, Stage's ``typetable.cc``: one line per world-file kind.

A kind says which model class holds it, how its own properties load (the generic ones are
``load_model``'s), which array senses every model of it in one batch, which Player interfaces
each of its models serves and which child entities it takes (a ranger's ``sensor``). The World
builds models, and the device server devices, by walking this table; neither names a kind.

Adding a sensor kind is a model file (``server/sim/models/X.py``: ``XModel``, ``load_X``,
``XArray``, a ``FirstHitArray`` or an ``AllHitsArray`` of ``models/array.py``), an interface
handler (``server/service/interfaces/X.py``, an ``InterfaceHandler``), a proxy
(``proxies/X.py``) and one line here, one in ``server/service/interfaces/__init__.py`` and one
in ``proxies/__init__.py``. The bumper is the worked example; ``tests/test_seams.py`` checks
every kind's array and handler against their protocols.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from .models.array import SensorArray
from .models.blobfinder import BlobfinderArray, BlobfinderModel, load_blobfinder
from .models.bumper import BumperArray, BumperModel, load_bumper
from .models.camera import CameraArray, CameraModel, load_camera
from .models.model import Model
from .models.position import PositionModel, load_position
from .models.ranger import RangerArray, RangerModel, load_ranger
from .worldfile import Entity


@dataclass(frozen=True)
class Kind:
    """One world-file model kind."""

    model: type[Model]
    load: Callable[[Entity, Model], None] | None = None  # the kind's own properties
    #: senses every model of the kind together (sensing.py); None: the kind does not sense
    array: type[SensorArray] | None = None
    interfaces: tuple[str, ...] = ()  # Player interfaces its models serve (service/interfaces)
    children: tuple[str, ...] = ()  # child entities that are part of it, not models


KINDS: dict[str, Kind] = {
    "model": Kind(Model),
    "position": Kind(PositionModel, load_position, None, ("position2d", "diffwheels")),
    "ranger": Kind(RangerModel, load_ranger, RangerArray, ("ranger",), ("sensor",)),
    "blobfinder": Kind(BlobfinderModel, load_blobfinder, BlobfinderArray, ("blobfinder",)),
    "camera": Kind(CameraModel, load_camera, CameraArray, ("camera",)),
    "bumper": Kind(BumperModel, load_bumper, BumperArray, ("bumper",)),
}

#: Entities that belong to their model (a body's blocks, a ranger's sensors), never models.
PART_ENTITIES = ("block", "sensor")


def kind_of(m: Model) -> str:
    """The registry name of a model's kind (``model`` for a kind zenstage does not simulate)."""
    return m.kind if m.kind in KINDS else "model"
