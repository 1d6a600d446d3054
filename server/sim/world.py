"""World: a world file's state in time: stepping, collisions, episodes, seeded resets.

Pure simulation: no transport, no drawing, no printing. The model tree and every body's
outline are the scene's (``scene.py``), the sensor arrays the sensing's
(``sensing.py``); the World keeps the state and moves it on. One step is one
``interval_sim``:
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

from ..casters.raycast import RayCaster
from . import geometry, placement, scene, worldfile
from .kinds import KINDS, kind_of
from .models.array import SensorArray
from .models.blobfinder import Blob, BlobfinderModel
from .models.camera import CameraModel
from .models.model import Model
from .models.position import PositionArray, PositionModel
from .models.ranger import RangerModel, RangerReading
from .physics import Physics
from .sensing import Sensing
from .worldfile import WorldFile, WorldFileError

#: The ray casters a World can use: the compiled one (default), and the numpy reference
#: (``ZENSTAGE_CASTER=numpy``, or ``load(..., caster="numpy")``; ``zenstage bench`` compares).
CASTERS = ("compiled", "numpy")

#: Stage's world defaults (libstage/world.cc).
DEFAULT_INTERVAL_SIM_MS = 100.0
DEFAULT_RESOLUTION = 0.02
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
    #: the robots' names and their collision counts (the drive's, counted in the step)
    names: tuple[str, ...] = ()
    counts: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))

    @property
    def collisions(self) -> dict[str, int]:
        """Each robot's collisions this episode (read off the counts now: a new dict)."""
        return dict(zip(self.names, self.counts.tolist(), strict=True))


class World:
    """A simulated Stage world. Build with :func:`load` or ``World(WorldFile)``."""

    def __init__(self, wf: WorldFile, seed: int = 0, caster: str | None = None) -> None:
        self.wf = wf
        self.caster_kind = caster or os.environ.get("ZENSTAGE_CASTER", "compiled")
        if self.caster_kind not in CASTERS:
            raise ValueError(f"caster must be one of {', '.join(CASTERS)}, got {caster!r}")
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
        self.place_clearance = w.read_length("place_clearance", DEFAULT_PLACE_CLEARANCE)
        repeat = w.read_float("collision_repeat", DEFAULT_COLLISION_REPEAT_S)
        if repeat < 0:
            raise WorldFileError(w.where("collision_repeat"), "collision_repeat must be >= 0 (s)")
        #: steps of one stall between two counted collisions (0: count a contact once)
        self.collision_repeat_steps = max(1, round(repeat / self.interval_sim)) if repeat else 0
        w.touch(*IGNORED_WORLD_PROPS, "size")
        #: Sensors are computed after every step; a benchmark of motion alone turns this off.
        self.sensing = True

        tree = scene.build_tree(wf)
        wf.report_unused()
        self.window = tree.window
        self.models: list[Model] = tree.models
        self.by_name: dict[str, Model] = tree.by_name
        self.place_boxes = tree.place_boxes
        self.positions: list[PositionModel] = []
        for m in self.models:
            if not isinstance(m, PositionModel):
                continue
            carrier = scene.root_mover(m)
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
        #: models of each kind, registry order (kind name -> models in tree order)
        self.of_kind: dict[str, list[Model]] = {k: [] for k in KINDS}
        for m in self.models:
            self.of_kind[kind_of(m)].append(m)
        self.scene = scene.Scene(self.models, self.positions)
        self._set_goals()
        self._build_scene()
        self.reset(seed)

    # -- the scene's parts ----------------------------------------------------------------
    def _build_scene(self) -> None:
        """Physics, ray caster and sensor arrays from the scene's outlines (each layout)."""
        sc = self.scene
        self.static_parts = sc.static_parts()
        active = [m.obstacle_return for m in self.positions]
        extent = [min(m.size[0], m.size[1]) for m in self.positions]
        self.physics = Physics(
            self.static_parts, sc.mover_parts(), active, np.array(extent), self.resolution
        )
        self.physics.attach()
        if self.caster_kind == "compiled":
            from ..casters.fastcast import CompiledCaster

            self.caster = CompiledCaster(*sc.ray_segments(), len(self.positions))
        else:
            self.caster = RayCaster(*sc.ray_segments(), len(self.positions))
        arrays: dict[str, SensorArray] = {}
        rows: dict[int, tuple[SensorArray, int]] = {}
        for name, kind in KINDS.items():
            models = self.of_kind[name]
            if kind.array is None or not models:
                continue
            a = kind.array(models, [sc.mount(m) for m in models])
            arrays[name] = a
            rows.update({m.index: (a, k) for k, m in enumerate(models)})
        start = np.array([m.pose2d for m in self.positions]).reshape(-1, 3)
        self.sensors = Sensing(arrays, rows, self.caster, start)

    def root_mover(self, m: Model) -> PositionModel | None:
        """The top-most position model carrying ``m`` (itself if none above), or None."""
        return scene.root_mover(m)

    def frame(self, m: Model) -> tuple[tuple[float, float, float], float]:
        """Pose of ``m`` in its root mover's frame (the world's if static) and base height."""
        return scene.frame(m)

    # -- sensors --------------------------------------------------------------------------
    def sense(self) -> None:
        """Compute every sensor's data for the current poses (done after each step)."""
        self.sensors.sense(self.poses, self.noise_rng)

    def reading(self, m: Model):
        """Sensor model ``m``'s current data (ranges, blobs, an image, bumper states)."""
        return self.sensors.reading(m)

    @property
    def rangers(self) -> list[RangerModel]:
        return self.of_kind["ranger"]

    @property
    def blobfinders(self) -> list[BlobfinderModel]:
        return self.of_kind["blobfinder"]

    @property
    def cameras(self) -> list[CameraModel]:
        return self.of_kind["camera"]

    def ranger_reading(self, m: RangerModel) -> RangerReading:
        return self.reading(m)

    def blobs(self, m: BlobfinderModel) -> list[Blob]:
        return self.reading(m)

    def image(self, m: CameraModel) -> np.ndarray:
        return self.reading(m)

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
        names = tuple(m.name for m in self.positions)
        self.episode = Episode(names=names, counts=self.drive.collisions)
        if self.sensing:
            self.sense()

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
                rel = scene.relative_pose(part, m)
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
                rel = scene.relative_pose(g, top)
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
        self.scene.build()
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
        if stalled.any():  # each robot's collisions count here (the episode reads them)
            d.stall_steps = np.where(stalled, d.stall_steps + 1, 0)
            if self.collision_repeat_steps:  # the stall's first step, then every repeat
                began = stalled & ((d.stall_steps - 1) % self.collision_repeat_steps == 0)
            else:
                began = stalled & (d.stall_steps == 1)
            d.collisions += began
        else:  # nobody stalled (most steps): no counting to do
            d.stall_steps[:] = 0
        d.stall = stalled
        self.poses = poses
        self.drive.localize(poses, dt)
        if self.sensing:
            self.sense()
        self.step_count += 1
        self.time = self.step_count * dt
        self._judge()

    def _set_goals(self) -> None:
        """Goal zones in world coordinates, with bounding boxes for a cheap first test."""
        self.goals = [(m, self.scene.zone_polygons(m)) for m in self.models if m.goal]
        self._goal_boxes = [
            (m, p, p.min(axis=0), p.max(axis=0)) for m, polys in self.goals for p in polys
        ]

    def _judge(self) -> None:
        xy = self.poses[:, :2]
        one = len(xy) == 1
        if one:  # one robot: the bounding-box test in scalars, a tenth of the array calls
            x, y = xy[0].tolist()
        for _m, poly, lo, hi in self._goal_boxes:
            if one:
                if not (lo[0] <= x <= hi[0] and lo[1] <= y <= hi[1]):
                    continue
            elif not np.any(np.all((xy >= lo) & (xy <= hi), axis=1)):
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
        pose, _ = scene.frame(m)
        root = scene.root_mover(m)
        if root is None:
            return pose
        rp = tuple(self.poses[root.slot])
        return geometry.compose(rp, pose) if m is not root else rp

    def bounds(self) -> tuple[float, float, float, float]:
        """(xmin, ymin, xmax, ymax) of everything in the world, for drawing."""
        pts = [p.edges[:, :2] for p in self.static_parts] + [
            p.edges[:, 2:] for p in self.static_parts
        ]
        for o in self.scene.static:
            pts.extend(e[:, :2] for e in o.edges)
        if len(self.poses):
            pts.append(self.poses[:, :2])
        for _, polys in self.goals:
            pts.extend(polys)
        if not pts:
            return (-1.0, -1.0, 1.0, 1.0)
        allp = np.vstack(pts)
        return (*allp.min(axis=0), *allp.max(axis=0))


def load(path: str, seed: int = 0, caster: str | None = None) -> World:
    """Load and build a world file. Raises WorldFileError with a one-line message."""
    return World(worldfile.load(path), seed, caster)
