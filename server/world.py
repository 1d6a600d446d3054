"""World: models built from a world file, time stepped, collisions counted, episodes judged.

Pure simulation: no transport, no drawing, no printing. One step is one ``interval_sim``:
every position model's command becomes a proposed pose, the physics refuses moves that overlap
an obstacle (the robot stalls; a collision is counted when a stall begins and again for each
``collision_repeat`` seconds it lasts), odometry is
integrated, and the episode is judged (a robot reached a goal zone, or ``quit_time`` passed).
Every random choice comes from one seed through :meth:`World.reset`.
"""

from __future__ import annotations

import hashlib
import os
from dataclasses import dataclass, field

import numpy as np

from . import geometry, placement, raycast, worldfile
from .models.blobfinder import Blob, BlobfinderArray, BlobfinderModel, load_blobfinder
from .models.camera import CameraArray, CameraModel, load_camera
from .models.model import Model, default_name, load_model
from .models.position import PositionArray, PositionModel, load_position
from .models.ranger import RangerArray, RangerModel, RangerReading, load_ranger
from .physics import MoverPart, Physics, StaticPart
from .raycast import RayCaster, Segments
from .worldfile import Entity, WorldFile, WorldFileError

#: Stage's world defaults (libstage/world.cc).
DEFAULT_INTERVAL_SIM_MS = 100.0
DEFAULT_RESOLUTION = 0.02
#: Kinds zenstage simulates beyond the plain model.
SIMULATED_KINDS = ("model", "position", "ranger", "blobfinder", "camera")
#: Top-level properties Stage's GUI or its legacy formats read; zenstage reads and ignores them.
IGNORED_WORLD_PROPS = (
    "paused",
    "show_clock",
    "show_clock_interval",
    "confirm_on_quit",
    "interval_real",
    "gui_disable",
    "threads",
)

#: Chosen: default gap (m) between models re-placed by ``place_random``.
DEFAULT_PLACE_CLEARANCE = 0.3
#: Chosen: a stall that lasts counts one more collision for every this many seconds of it
#: (world property ``collision_repeat``; 0 counts a contact once, however long it lasts), so a
#: robot pinned against a wall for minutes is not a cheap run.
DEFAULT_COLLISION_REPEAT_S = 1.0

RUNNING = "running"
GOAL = "goal"
TIMEOUT = "timeout"


@dataclass
class Episode:
    """What the current episode has come to."""

    status: str = RUNNING
    robot: str | None = None  # the robot that reached a goal
    time: float | None = None  # sim time when it ended (s)
    collisions: dict[str, int] = field(default_factory=dict)


class World:
    """A simulated Stage world. Build with :func:`load` or ``World(WorldFile)``."""

    def __init__(self, wf: WorldFile, seed: int = 0) -> None:
        self.wf = wf
        w = wf.world
        self.path = wf.path
        self.name = w.read_string("name", os.path.splitext(os.path.basename(wf.path))[0])
        self.interval_sim = w.read_float("interval_sim", DEFAULT_INTERVAL_SIM_MS) / 1000.0
        if self.interval_sim <= 0:
            raise WorldFileError(w.where("interval_sim"), "interval_sim must be positive (ms)")
        self.quit_time = w.read_float("quit_time", 0.0)
        self.resolution = w.read_length("resolution", DEFAULT_RESOLUTION)
        if self.resolution <= 0:
            raise WorldFileError(w.where("resolution"), "resolution must be positive (m)")
        self.speedup = w.read_float("speedup", 1.0)
        self.threads = w.read_int("threads", 1)
        self.place_clearance = w.read_length("place_clearance", DEFAULT_PLACE_CLEARANCE)
        repeat = w.read_float("collision_repeat", DEFAULT_COLLISION_REPEAT_S)
        if repeat < 0:
            raise WorldFileError(w.where("collision_repeat"), "collision_repeat must be >= 0 (s)")
        #: steps of one stall between two counted collisions (0: count a contact once)
        self.collision_repeat_steps = max(1, round(repeat / self.interval_sim)) if repeat else 0
        w.touch(*IGNORED_WORLD_PROPS, "size")
        self.window: dict[str, object] = {}

        self.models: list[Model] = []
        self.by_name: dict[str, Model] = {}
        self.place_boxes: dict[int, tuple[float, float, float, float]] = {}
        #: Sensors are computed after every step; a benchmark of motion alone turns this off.
        self.sensing = True
        self._counts: dict = {}
        for e in w.children:
            if e.kind == "window":
                for p in e.props.values():
                    p.used = True
                    self.window[p.name] = [v.value for v in p.values]
                continue
            if e.kind in ("block", "sensor"):
                raise WorldFileError(e.loc, f"'{e.kind}' must be inside a model")
            self._build(e, None)
        wf.report_unused()

        self.positions: list[PositionModel] = []
        for m in self.models:
            if not isinstance(m, PositionModel):
                continue
            carrier = self.root_mover(m)
            if carrier is not m:
                self.wf.warn(
                    m.entity.loc,
                    f'position model "{m.name}" is carried by "{carrier.name}"; '
                    "its drive is ignored",
                )
                continue
            self.positions.append(m)
        self.robots: dict[str, PositionModel] = {m.name: m for m in self.positions}
        self.drive = PositionArray(self.positions)
        self._set_goals()
        self.rangers = [m for m in self.models if isinstance(m, RangerModel)]
        self.blobfinders = [m for m in self.models if isinstance(m, BlobfinderModel)]
        self.cameras = [m for m in self.models if isinstance(m, CameraModel)]
        #: model index -> row in its sensor array (rangers, blobfinders, cameras)
        self._row = {
            m.index: k
            for group in (self.rangers, self.blobfinders, self.cameras)
            for k, m in enumerate(group)
        }
        self._build_scene()
        self.reset(seed)

    # -- construction ---------------------------------------------------------------------
    def _build(self, e: Entity, parent: Model | None) -> Model:
        kind = e.kind
        if kind not in SIMULATED_KINDS:
            self.wf.warn(
                e.loc, f"model type '{kind}' is not simulated by zenstage; loaded as a plain model"
            )
        name = e.read_string("name", "") or default_name(parent, kind, self._counts)
        if name in self.by_name:
            raise WorldFileError(e.where("name"), f'duplicate model name "{name}"')
        if kind == "position":
            m: Model = load_model(e, parent, name, PositionModel)
            load_position(e, m)
        elif kind == "ranger":
            m = load_model(e, parent, name, RangerModel)
            load_ranger(e, m)
        elif kind == "blobfinder":
            m = load_model(e, parent, name, BlobfinderModel)
            load_blobfinder(e, m)
        elif kind == "camera":
            m = load_model(e, parent, name, CameraModel)
            load_camera(e, m)
        else:
            m = load_model(e, parent, name)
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
            self.place_boxes[len(self.models)] = box
        m.index = len(self.models)
        self.models.append(m)
        self.by_name[name] = m
        if parent is not None:
            parent.children.append(m)
        for c in e.children:
            if c.kind in ("block", "sensor"):
                if c.kind == "sensor" and kind != "ranger":
                    raise WorldFileError(c.loc, f"a sensor must be inside a ranger, not a {kind}")
                continue
            if c.kind == "window":
                raise WorldFileError(c.loc, "'window' must be at the top level")
            self._build(c, m)
        return m

    def root_mover(self, m: Model) -> PositionModel | None:
        """The top-most position model carrying ``m`` (itself if none above), or None."""
        top, node = None, m
        while node is not None:
            if isinstance(node, PositionModel):
                top = node
            node = node.parent
        return top

    def frame(self, m: Model) -> tuple[tuple[float, float, float], float]:
        """Pose of ``m`` in its root mover's frame (the world's if static) and its base height.

        Heights stack as in Stage: a child stands on its parent's top when the parent has
        ``stack_children 1`` (the default).
        """
        root = self.root_mover(m)
        chain, node = [], m
        while node is not None and node is not root:
            chain.append(node)
            node = node.parent
        pose = (0.0, 0.0, 0.0)
        for c in reversed(chain):
            pose = geometry.compose(pose, c.pose2d)
        z, node = 0.0, m
        while node is not None:
            z += node.pose[2]
            if node.parent is not None and node.parent.stack_children:
                z += node.parent.size[2]
            node = node.parent
        return pose, z

    def _goal_polygon(self, m: Model) -> list[np.ndarray]:
        pose, _ = self.frame(m)
        polys = [b.points for b in m.blocks] or [
            geometry.rect(m.origin[0], m.origin[1], *m.size[:2])
        ]
        return [geometry.transform_points(p, pose) for p in polys]

    def _build_scene(self) -> None:
        self._build_physics()
        self._build_sensing()

    def mount(self, m: Model) -> tuple[int, tuple[float, float, float], float]:
        """Where a sensor sits: (robot slot or -1, pose in that robot's frame, base height)."""
        pose, z = self.frame(m)
        root = self.root_mover(m)
        return (root.slot if root is not None else -1), pose, z

    def _segments(self, m: Model, pose, z: float, slot: int) -> Segments:
        """The outline of ``m``'s body at ``pose`` as ray-castable segments."""
        parts = []
        for b in m.blocks:
            parts.append((geometry.polygon_edges(b.points), b.color or m.color, b.zmin, b.zmax))
        if len(m.segments):
            parts.append((m.segments, m.color, 0.0, m.size[2]))
        edges, cols, z0, z1 = [], [], [], []
        for e, c, lo, hi in parts:
            a = geometry.transform_points(e[:, :2], pose)
            b = geometry.transform_points(e[:, 2:], pose)
            edges.append(np.hstack([a, b]))
            cols.append(np.tile(c, (len(e), 1)))
            z0.append(np.full(len(e), z + lo))
            z1.append(np.full(len(e), z + hi))
        n = sum(len(e) for e in edges)
        vis = np.array(
            [
                m.ranger_return >= 0,
                m.blob_return,
                m.ranger_return >= 0 or m.blob_return or m.obstacle_return,
            ]
        )
        return Segments(
            np.vstack(edges),
            np.full(n, m.index, dtype=np.int64),
            np.full(n, slot, dtype=np.int64),
            np.repeat(vis[:, None], n, axis=1),
            np.full(n, float(m.ranger_return)),
            np.vstack(cols),
            np.concatenate(z0),
            np.concatenate(z1),
        )

    def _build_sensing(self) -> None:
        """The ray caster (same outlines as the physics) and the batched sensor models."""
        static, templates = [], []
        for m in self.models:
            if not m.has_body:
                continue
            pose, z = self.frame(m)
            root = self.root_mover(m)
            if root is None:
                static.append(self._segments(m, pose, z, -1))
        for r in self.positions:
            for m in [r, *r.descendants()]:
                if m.has_body:
                    pose, z = self.frame(m)
                    templates.append(self._segments(m, pose, z, r.slot))
        self.caster = RayCaster(
            Segments.concat(static), Segments.concat(templates), len(self.positions)
        )
        self.ranger_array = RangerArray(self.rangers, [self.mount(m) for m in self.rangers])
        self.blob_array = BlobfinderArray(
            self.blobfinders, [self.mount(m) for m in self.blobfinders]
        )
        self.camera_array = CameraArray(self.cameras, [self.mount(m) for m in self.cameras])
        self._build_fused()

    def _build_fused(self) -> None:
        """For small worlds: rangers' and blobfinders' rays in one precomputed-mask matrix,
        and the cameras' in another."""
        self._fused = None
        self._camera_plan = None
        cam = self.camera_array
        if len(cam.local):
            self.caster.update(np.array([m.pose2d for m in self.positions]).reshape(-1, 3))
            if len(cam.local) * len(self.caster.current.edges) <= raycast.BRUTE_FORCE_MAX_PAIRS:
                plan = self.caster.fused_plan(self.caster.static_mask(cam.rays()))
                self._camera_plan = plan if plan[2] is not None else None
        ra, ba = self.ranger_array, self.blob_array
        n = len(ra.local) + len(ba.local)
        if n == 0:
            return
        self.caster.update(np.array([m.pose2d for m in self.positions]).reshape(-1, 3))
        if n * len(self.caster.current.edges) > raycast.BRUTE_FORCE_MAX_PAIRS:
            return
        kind = np.concatenate(
            [np.full(len(ra.local), raycast.RANGER), np.full(len(ba.local), raycast.BLOB)]
        )
        rays = raycast.Rays(
            np.zeros(n),
            np.zeros(n),
            np.zeros(n),
            np.concatenate([ra.length, ba.length]),
            np.concatenate([ra.z, ba.z]),
            np.concatenate([ra.slot, ba.slot]),
            kind,
        )
        self._fused = (
            np.vstack([ra.local, ba.local]),
            rays.slot,
            rays.length,
            self.caster.fused_plan(self.caster.static_mask(rays)),
            len(ra.local),
        )

    def sense(self) -> None:
        """Compute every sensor's data for the current poses (done after each step)."""
        fused_static = self._fused is not None and self._fused[3][2] is not None
        if not fused_static or (self.cameras and self._camera_plan is None):
            self.caster.update(self.poses)  # robot bodies are seen by someone: move them
        if self._fused is not None:
            local, slot, length, plan, nr = self._fused
            ox, oy, ang = raycast.place_rays(local, slot, self.poses)
            ang[:nr] = self.ranger_array.perturb(ang[:nr], self.noise_rng)
            h = self.caster.first_hits_masked(ox, oy, ang, length, plan)
            if nr:
                part = raycast.Hits(h.dist[:nr], h.seg[:nr])
                self.ranger_array.finish(
                    ox[:nr], oy[:nr], ang[:nr], part, self.caster, self.noise_rng
                )
            if len(local) > nr:
                part = raycast.Hits(h.dist[nr:], h.seg[nr:])
                self.blob_array.finish(ox[nr:], oy[nr:], ang[nr:], part, self.caster)
        else:
            if self.rangers:
                self.ranger_array.update(self.caster, self.poses, self.noise_rng)
            if self.blobfinders:
                self.blob_array.update(self.caster, self.poses)
        if self.cameras:
            self.camera_array.update(self.caster, self.poses, self._camera_plan)

    def ranger_reading(self, m: RangerModel) -> RangerReading:
        return self.ranger_array.reading(self._row[m.index])

    def blobs(self, m: BlobfinderModel) -> list[Blob]:
        return self.blob_array.blobs[self._row[m.index]]

    def image(self, m: CameraModel) -> np.ndarray:
        return self.camera_array.images[self._row[m.index]]

    def _build_physics(self) -> None:
        static: list[StaticPart] = []
        movers: list[list[MoverPart]] = [[] for _ in self.positions]
        for m in self.models:
            if not m.has_body or not m.obstacle_return:
                continue
            pose, z = self.frame(m)
            root = self.root_mover(m)
            blocks_z = [(b.zmin, b.zmax) for b in m.blocks] or [(0.0, m.size[2])]
            z0, z1 = z + min(b[0] for b in blocks_z), z + max(b[1] for b in blocks_z)
            if len(m.segments):
                z1 = max(z1, z + m.size[2])
            if root is None:
                edges = m.body_edges()
                a = geometry.transform_points(edges[:, :2], pose)
                b = geometry.transform_points(edges[:, 2:], pose)
                static.append(StaticPart(m.index, np.hstack([a, b]), z0, z1))
            else:
                polys = [geometry.transform_points(b.points, pose) for b in m.blocks]
                seg = m.segments
                if len(seg):
                    seg = np.hstack(
                        [
                            geometry.transform_points(seg[:, :2], pose),
                            geometry.transform_points(seg[:, 2:], pose),
                        ]
                    )
                movers[root.slot].append(MoverPart(m.index, polys, seg, z0, z1))
        active = [m.obstacle_return for m in self.positions]
        extent = [min(m.size[0], m.size[1]) for m in self.positions]
        self.static_parts = static
        self.physics = Physics(static, movers, active, np.array(extent), self.resolution)
        self.physics.attach()

    # -- state ----------------------------------------------------------------------------
    def reset(self, seed: int = 0) -> None:
        """Back to the initial world; every random stream restarts from ``seed``."""
        self.seed = int(seed)
        streams = np.random.SeedSequence(self.seed).spawn(len(self.models) + 2)
        self.rngs = [np.random.default_rng(s) for s in streams[: len(self.models)]]
        self.noise_rng = np.random.default_rng(streams[-1])  # sensor noise, drawn in model order
        self.step_count = 0
        self.time = 0.0
        if self.place_boxes:
            self._replace(np.random.default_rng(streams[-2]))
        # Current robot poses live here, one row per position model (x, y, heading); a
        # position model's own ``pose`` is its start pose for this episode.
        self.poses = np.array([m.pose2d for m in self.positions], dtype=float).reshape(-1, 3)
        self.drive.reset(self.poses, [self.rngs[m.index] for m in self.positions])
        self.episode = Episode(collisions={m.name: 0 for m in self.positions})
        if self.sensing:
            self.sense()

    def _relative_pose(self, m: Model, ancestor: Model) -> tuple[float, float, float]:
        chain, node = [], m
        while node is not ancestor:
            chain.append(node)
            node = node.parent
        pose = (0.0, 0.0, 0.0)
        for c in reversed(chain):
            pose = geometry.compose(pose, c.pose2d)
        return pose

    def _replace(self, rng: np.random.Generator) -> None:
        """Draw new poses for the ``place_random`` models and rebuild what depends on them."""
        placed = set()
        for idx in self.place_boxes:
            placed |= {idx, *(d.index for d in self.models[idx].descendants())}
        items = []
        for idx, box in self.place_boxes.items():
            m = self.models[idx]
            polys, pts = [], [np.zeros((1, 2))]
            for part in [m, *m.descendants()]:
                if part.goal or not part.obstacle_return:
                    continue  # a goal zone or a see-through child does not block the robot
                rel = self._relative_pose(part, m)
                for b in part.blocks:
                    polys.append(geometry.transform_points(b.points, rel))
                    pts.append(polys[-1])
            if not polys:
                polys = [geometry.rect(m.origin[0], m.origin[1], *m.size[:2])]
                pts.append(polys[0])
            radius = float(np.hypot(*np.vstack(pts).T).max())
            items.append(placement.Placeable(idx, box, radius, polys, isinstance(m, PositionModel)))
        fixed = [p.edges for p in self.static_parts if p.model_index not in placed]
        goals = []
        for g, polys in self.goals:
            top = ([g, *g.ancestors()])[-1]
            if top.index in placed:
                rel = self._relative_pose(g, top)
                base = [b.points for b in g.blocks] or [
                    geometry.rect(g.origin[0], g.origin[1], *g.size[:2])
                ]
                goals.append((top.index, [geometry.transform_points(p, rel) for p in base]))
            else:
                goals.append((None, polys))
        try:
            poses = placement.place(
                items,
                np.vstack(fixed) if fixed else np.zeros((0, 4)),
                goals,
                self.place_clearance,
                rng,
            )
        except placement.PlacementError as err:
            raise WorldFileError(self.wf.world.where("place_clearance"), str(err)) from None
        for idx, (x, y, a) in poses.items():
            self.models[idx].pose[[0, 1, 3]] = (x, y, a)
        self._set_goals()
        self._build_scene()

    def robot(self, name: str) -> PositionModel:
        """The position model called ``name``; a KeyError lists the known robots."""
        try:
            return self.robots[name]
        except KeyError:
            known = ", ".join(sorted(self.robots)) or "none"
            raise KeyError(f'unknown robot "{name}" (known: {known})') from None

    def set_speed(self, name: str, vx: float, vy: float = 0.0, va: float = 0.0) -> None:
        self.drive.set_speed(self.robot(name).slot, vx, vy, va)

    def goto(self, name: str, x: float, y: float, a: float) -> None:
        self.drive.goto(self.robot(name).slot, x, y, a)

    def set_pose(self, name: str, x: float, y: float, a: float) -> None:
        """Teleport a robot (Player's SimulationProxy::SetPose2d); no collision test."""
        i = self.robot(name).slot
        self.poses[i] = (x, y, float(geometry.normalize_angle(a)))

    @property
    def done(self) -> bool:
        return self.episode.status != RUNNING

    def step(self) -> None:
        """Advance one ``interval_sim``. Does nothing once the episode has ended."""
        if self.done:
            return
        dt = self.interval_sim
        proposed = self.drive.propose(self.poses, dt)
        poses, stalled = self.physics.move(self.poses, proposed)
        d = self.drive
        d.stall_steps = np.where(stalled, d.stall_steps + 1, 0)
        if self.collision_repeat_steps:  # the stall's first step, then every repeat
            began = stalled & ((d.stall_steps - 1) % self.collision_repeat_steps == 0)
        else:
            began = stalled & (d.stall_steps == 1)
        d.collisions += began
        d.stall = stalled
        self.poses = poses
        self.drive.localize(poses, dt)
        if self.sensing:
            self.sense()
        self.step_count += 1
        self.time = self.step_count * dt
        if began.any():
            for i in np.nonzero(began)[0]:
                self.episode.collisions[self.positions[i].name] += 1
        self._judge()

    def _set_goals(self) -> None:
        """Goal zones in world coordinates, with bounding boxes for a cheap first test."""
        self.goals = [(m, self._goal_polygon(m)) for m in self.models if m.goal]
        self._goal_boxes = [
            (m, p, p.min(axis=0), p.max(axis=0)) for m, polys in self.goals for p in polys
        ]

    def _judge(self) -> None:
        xy = self.poses[:, :2]
        for _m, poly, lo, hi in self._goal_boxes:
            if not np.any(np.all((xy >= lo) & (xy <= hi), axis=1)):
                continue
            inside = geometry.points_in_polygon(xy, poly)
            if inside.any():
                i = int(np.nonzero(inside)[0][0])
                self.episode.status = GOAL
                self.episode.robot = self.positions[i].name
                self.episode.time = self.time
                return
        if self.quit_time > 0 and self.time >= self.quit_time - 1e-9:
            self.episode.status = TIMEOUT
            self.episode.time = self.time

    def state_hash(self) -> str:
        """SHA-256 of every robot pose, estimate, stall and collision count (bit-exact)."""
        h = hashlib.sha256()
        h.update(np.ascontiguousarray(self.poses, dtype=np.float64).tobytes())
        h.update(np.ascontiguousarray(self.drive.est, dtype=np.float64).tobytes())
        h.update(self.drive.stall.tobytes())
        h.update(self.drive.collisions.tobytes())
        return h.hexdigest()

    def global_pose(self, m: Model) -> tuple[float, float, float]:
        """Where ``m`` is now in world coordinates (x, y, heading)."""
        pose, _ = self.frame(m)
        root = self.root_mover(m)
        if root is None:
            return pose
        rp = tuple(self.poses[root.slot])
        return geometry.compose(rp, pose) if m is not root else rp

    def bounds(self) -> tuple[float, float, float, float]:
        """(xmin, ymin, xmax, ymax) of everything in the world, for drawing."""
        pts = [p.edges[:, :2] for p in self.static_parts] + [
            p.edges[:, 2:] for p in self.static_parts
        ]
        for m in self.models:
            if self.root_mover(m) is None and m.has_body:
                pose, _ = self.frame(m)
                pts.append(geometry.transform_points(m.body_edges()[:, :2], pose))
        if len(self.poses):
            pts.append(self.poses[:, :2])
        for _, polys in self.goals:
            pts.extend(polys)
        if not pts:
            return (-1.0, -1.0, 1.0, 1.0)
        allp = np.vstack(pts)
        return (*allp.min(axis=0), *allp.max(axis=0))


def load(path: str, seed: int = 0) -> World:
    """Load and build a world file. Raises WorldFileError with a one-line message."""
    return World(worldfile.load(path), seed)
