"""The scene: the model tree built from a world file, its frames, and every body's outline.

:func:`build_tree` turns the world file's entities into models by the kind registry
(``kinds.py``). :class:`Scene` owns where things are: each model's frame on the robot
that carries it (or the world), and each body's outline, built once per layout and handed both
to the physics (``StaticPart``, ``MoverPart``) and to the ray caster (``Segments``), so the two
always agree on what is where.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ..casters import raycast
from ..casters.raycast import Segments
from . import geometry
from .kinds import KINDS, PART_ENTITIES
from .models.model import Model, default_name, load_model
from .models.position import PositionModel
from .physics import MoverPart, StaticPart
from .worldfile import Entity, WorldFile, WorldFileError

#: Which bodies each ray kind sees (one row of ``Segments.visible`` each, raycast's order).
VISIBILITY: dict[int, Callable[[Model], bool]] = {
    raycast.RANGER: lambda m: m.ranger_return >= 0,
    raycast.BLOB: lambda m: bool(m.blob_return),
    raycast.CAMERA: lambda m: m.ranger_return >= 0 or bool(m.blob_return or m.obstacle_return),
    raycast.BODY: lambda m: bool(m.obstacle_return),
}


@dataclass
class Tree:
    """The models of a world file, in file order (a model's index is its place here)."""

    models: list[Model] = field(default_factory=list)
    by_name: dict[str, Model] = field(default_factory=dict)
    #: model index -> the [xmin ymin xmax ymax] box its pose is drawn from at each reset
    place_boxes: dict[int, tuple[float, float, float, float]] = field(default_factory=dict)
    window: dict[str, object] = field(default_factory=dict)
    counts: dict = field(default_factory=dict)


def build_tree(wf: WorldFile) -> Tree:
    """Every model of ``wf`` (a WorldFileError names file:line for a bad one)."""
    tree = Tree()
    for e in wf.world.children:
        if e.kind == "window":
            for p in e.props.values():
                p.used = True
                tree.window[p.name] = [v.value for v in p.values]
            continue
        if e.kind in PART_ENTITIES:
            raise WorldFileError(e.loc, f"'{e.kind}' must be inside a model")
        _build(wf, tree, e, None)
    return tree


def _build(wf: WorldFile, tree: Tree, e: Entity, parent: Model | None) -> Model:
    kind = KINDS.get(e.kind)
    if kind is None:
        wf.warn(
            e.loc, f"model type '{e.kind}' is not simulated by zenstage; loaded as a plain model"
        )
        kind = KINDS["model"]
    name = e.read_string("name", "") or default_name(parent, e.kind, tree.counts)
    if name in tree.by_name:
        raise WorldFileError(e.where("name"), f'duplicate model name "{name}"')
    m = load_model(e, parent, name, kind.model)
    if kind.load is not None:
        kind.load(e, m)
    if e.has("place_random"):
        if parent is not None:
            raise WorldFileError(
                e.where("place_random"), "place_random is only for top-level models"
            )
        box = e.read_tuple("place_random", "llll", (0.0, 0.0, 0.0, 0.0))
        if box[0] > box[2] or box[1] > box[3]:
            raise WorldFileError(
                e.where("place_random"),
                "place_random must be [xmin ymin xmax ymax] with min <= max",
            )
        tree.place_boxes[len(tree.models)] = box
    m.index = len(tree.models)
    tree.models.append(m)
    tree.by_name[name] = m
    if parent is not None:
        parent.children.append(m)
    for c in e.children:
        if c.kind in PART_ENTITIES:
            if c.kind == "sensor" and "sensor" not in kind.children:
                raise WorldFileError(c.loc, f"a sensor must be inside a ranger, not a {e.kind}")
            continue
        if c.kind == "window":
            raise WorldFileError(c.loc, "'window' must be at the top level")
        _build(wf, tree, c, m)
    return m


def root_mover(m: Model) -> PositionModel | None:
    """The top-most position model carrying ``m`` (itself if none above), or None."""
    top, node = None, m
    while node is not None:
        if isinstance(node, PositionModel):
            top = node
        node = node.parent
    return top


def relative_pose(m: Model, ancestor: Model | None) -> tuple[float, float, float]:
    """Pose of ``m`` in the frame of ``ancestor`` (the world's if None)."""
    chain, node = [], m
    while node is not ancestor:
        chain.append(node)
        node = node.parent
    pose = (0.0, 0.0, 0.0)
    for c in reversed(chain):
        pose = geometry.compose(pose, c.pose2d)
    return pose


def frame(m: Model) -> tuple[tuple[float, float, float], float]:
    """Pose of ``m`` in its root mover's frame (the world's if static) and its base height.

    Heights stack as in Stage: a child stands on its parent's top when the parent has
    ``stack_children 1`` (the default).
    """
    pose = relative_pose(m, root_mover(m))
    z, node = 0.0, m
    while node is not None:
        z += node.pose[2]
        if node.parent is not None and node.parent.stack_children:
            z += node.parent.size[2]
        node = node.parent
    return pose, z


@dataclass
class Outline:
    """One body's outline, once, in its root mover's frame (the world's if static)."""

    model: Model
    slot: int  # the carrying robot, -1 for a static body
    pose: tuple[float, float, float]
    z: float  # base height (m)
    edges: list[np.ndarray]  # per part: (E, 4) block edges, then the plain segments
    parts: list[tuple[tuple, float, float]]  # per part: colour, zmin, zmax (relative to z)
    polygons: list[np.ndarray]  # block polygons, transformed
    segments: np.ndarray  # plain segments, transformed
    zrange: tuple[float, float]  # the body's absolute height range (physics)

    def ray_segments(self) -> Segments:
        """The outline as ray-castable segments."""
        m = self.model
        n = sum(len(e) for e in self.edges)
        vis = np.array([VISIBILITY[k](m) for k in range(raycast.RAY_KINDS)])
        parts = list(zip(self.edges, self.parts, strict=True))
        return Segments(
            np.vstack(self.edges),
            np.full(n, m.index, dtype=np.int64),
            np.full(n, self.slot, dtype=np.int64),
            np.repeat(vis[:, None], n, axis=1),
            np.full(n, float(m.ranger_return)),
            np.vstack([np.tile(c, (len(e), 1)) for e, (c, _, _) in parts]),
            np.concatenate([np.full(len(e), self.z + lo) for e, (_, lo, _) in parts]),
            np.concatenate([np.full(len(e), self.z + hi) for e, (_, _, hi) in parts]),
        )


def outline(m: Model, slot: int) -> Outline:
    """``m``'s body transformed into its root mover's (or the world's) frame."""
    pose, z = frame(m)
    raw = [(geometry.polygon_edges(b.points), b.color or m.color, b.zmin, b.zmax) for b in m.blocks]
    if len(m.segments):
        raw.append((m.segments, m.color, 0.0, m.size[2]))
    edges = [geometry.transform_edges(e, pose) for e, _, _, _ in raw]
    polygons = [geometry.transform_points(b.points, pose) for b in m.blocks]
    seg = geometry.transform_edges(m.segments, pose) if len(m.segments) else m.segments
    blocks_z = [(b.zmin, b.zmax) for b in m.blocks] or [(0.0, m.size[2])]
    z0, z1 = z + min(b[0] for b in blocks_z), z + max(b[1] for b in blocks_z)
    if len(m.segments):
        z1 = max(z1, z + m.size[2])
    return Outline(
        m, slot, pose, z, edges, [(c, lo, hi) for _, c, lo, hi in raw], polygons, seg, (z0, z1)
    )


class Scene:
    """Where every body is: outlines for the physics and the rays, rebuilt per layout."""

    def __init__(self, models: list[Model], positions: list[PositionModel]) -> None:
        self.models = models
        self.positions = positions
        self.build()

    def build(self) -> None:
        """Outlines of every body at the models' current poses (after a re-placement too)."""
        self.static: list[Outline] = []
        self.carried: list[Outline] = []  # in robot order, each robot's models in tree order
        for m in self.models:
            if m.has_body and root_mover(m) is None:
                self.static.append(outline(m, -1))
        for r in self.positions:
            for m in [r, *r.descendants()]:
                if m.has_body:
                    self.carried.append(outline(m, r.slot))

    # -- what the physics and the ray caster are built from ---------------------------------
    def static_parts(self) -> list[StaticPart]:
        """The static obstacles (obstacle_return), world coordinates."""
        return [
            StaticPart(o.model.index, np.vstack(o.edges), *o.zrange)
            for o in self.static
            if o.model.obstacle_return
        ]

    def mover_parts(self) -> list[list[MoverPart]]:
        """Each robot's solid pieces in its own frame, robot by robot."""
        movers: list[list[MoverPart]] = [[] for _ in self.positions]
        for o in self.carried:
            if o.model.obstacle_return:
                movers[o.slot].append(MoverPart(o.model.index, o.polygons, o.segments, *o.zrange))
        return movers

    def ray_segments(self) -> tuple[Segments, Segments]:
        """(static segments, robot-body templates) for the ray caster."""
        return (
            Segments.concat([o.ray_segments() for o in self.static]),
            Segments.concat([o.ray_segments() for o in self.carried]),
        )

    # -- frames -------------------------------------------------------------------------------
    @staticmethod
    def mount(m: Model) -> tuple[int, tuple[float, float, float], float]:
        """Where a sensor sits: (robot slot or -1, pose in that robot's frame, base height)."""
        pose, z = frame(m)
        root = root_mover(m)
        return (root.slot if root is not None else -1), pose, z

    @staticmethod
    def zone_polygons(m: Model) -> list[np.ndarray]:
        """A goal zone's footprint in world coordinates: its blocks, or its size rectangle."""
        pose, _ = frame(m)
        polys = [b.points for b in m.blocks] or [
            geometry.rect(m.origin[0], m.origin[1], *m.size[:2])
        ]
        return [geometry.transform_points(p, pose) for p in polys]
