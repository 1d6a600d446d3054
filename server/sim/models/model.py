"""The generic Stage ``model``: pose, size, origin, colour, body blocks, bitmaps, returns.

Everything every model kind shares, read as ``libstage/model_load.cc`` reads it. A model's body
is a list of :class:`Block` polygons plus plain segments (a traced bitmap, a boundary), all
expressed in the model's own frame: its ``pose`` with the ``origin`` offset already applied, so
placing the body needs only the model's global pose.
"""

from __future__ import annotations

import os
import zlib
from dataclasses import dataclass, field

import numpy as np

from .. import colors, geometry
from ..syntax import find_file, looked_for
from ..worldfile import Entity, WorldFileError

#: Stage's generic model defaults (libstage/model.cc doc block).
DEFAULT_SIZE = (0.1, 0.1, 0.1)
DEFAULT_COLOR = "red"

#: Kinds whose constructors clear Stage's default square body (sensors have no body).
BODYLESS_KINDS = ("ranger", "blobfinder", "camera", "fiducial", "bumper", "sensor")

#: Properties Stage reads that only its GUI, power model or plugins use. zenstage reads them
#: (so no "defined but not used" warning) and ignores them.
IGNORED_MODEL_PROPS = (
    "gui_grid",
    "gui_move",
    "gui_outline",
    "fiducial_return",
    "fiducial_key",
    "gripper_return",
    "mass",
    "map_resolution",
    "say",
    "alwayson",
    "ctrl",
    "trail_length",
    "trail_interval",
    "watts",
    "give_watts",
    "take_watts",
    "joules",
    "joules_capacity",
    "kjoules",
    "kjoules_capacity",
    "debug",
    "event_queue",
    "friction",
    "update_interval",
    "laser_return",
)


@dataclass
class Block:
    """A body polygon in the model frame, with its height range (m) and own colour if any."""

    points: np.ndarray
    zmin: float
    zmax: float
    color: colors.RGBA | None = None


def read_color(e: Entity, default: str) -> colors.RGBA:
    """``color_rgba`` wins over ``color``; an unknown X11 name is an error at its line.

    ``color "random"`` is Stage's random colour; here it is drawn from a generator seeded by
    where the model stands in its file, so a world looks the same every time it loads.
    """
    if e.has("color_rgba"):
        r, g, b, a = e.read_tuple("color_rgba", "ffff", (1.0, 0.0, 0.0, 1.0))
        return (r, g, b, a)
    name = e.read_string("color", default)
    if name == RANDOM_COLOR:
        seed = zlib.crc32(f"{os.path.basename(e.loc.path)}:{e.loc.line}:{e.loc.col}".encode())
        r, g, b = np.random.default_rng(seed).random(3)
        return (float(r), float(g), float(b), 1.0)
    c = colors.lookup(name)
    if c is None:
        raise WorldFileError(e.where("color"), f'unknown colour "{name}" (expected an X11 name)')
    if e.has("color_rgba"):
        e.touch("color_rgba")
    return c


#: Stage's ``color "random"`` (libstage/model_load.cc picks a random colour).
RANDOM_COLOR = "random"


@dataclass
class Model:
    """A Stage model. Subclasses add one concern each (position, ranger, ...)."""

    entity: Entity
    name: str
    kind: str
    parent: Model | None
    pose: np.ndarray  # local [x y z a] in the parent frame (m, m, m, rad)
    size: np.ndarray  # [x y z] (m)
    origin: np.ndarray  # [x y z a] body offset from pose
    color: colors.RGBA
    obstacle_return: bool
    ranger_return: float
    blob_return: bool
    boundary: bool
    stack_children: bool
    gui_nose: bool
    goal: bool
    blocks: list[Block] = field(default_factory=list)
    segments: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))
    bitmap_mask: np.ndarray | None = None
    bitmap_extent: tuple[float, float, float, float] | None = None  # model-frame x0 y0 x1 y1
    children: list[Model] = field(default_factory=list)
    index: int = -1

    @property
    def pose2d(self) -> tuple[float, float, float]:
        return (float(self.pose[0]), float(self.pose[1]), float(self.pose[3]))

    def ancestors(self) -> list[Model]:
        out, m = [], self.parent
        while m is not None:
            out.append(m)
            m = m.parent
        return out

    def descendants(self) -> list[Model]:
        out = []
        for c in self.children:
            out.append(c)
            out.extend(c.descendants())
        return out

    @property
    def has_body(self) -> bool:
        return bool(self.blocks) or len(self.segments) > 0


def load_model(e: Entity, parent: Model | None, name: str, cls: type[Model] = Model, **kw) -> Model:
    """Read the generic properties of ``e`` into a model of class ``cls``."""
    size = np.array(e.read_tuple("size", "lll", DEFAULT_SIZE), dtype=float)
    if np.any(size[:2] <= 0):
        raise WorldFileError(e.where("size"), "size must be positive in x and y")
    x, y, z, a = e.read_tuple("pose", "llla", (0.0, 0.0, 0.0, 0.0))
    ox, oy, oz, oa = e.read_tuple("origin", "llla", (0.0, 0.0, 0.0, 0.0))
    e.touch(*IGNORED_MODEL_PROPS)
    m = cls(
        entity=e,
        name=name,
        kind=e.kind,
        parent=parent,
        pose=np.array([x, y, z, a], dtype=float),
        size=size,
        origin=np.array([ox, oy, oz, oa], dtype=float),
        color=read_color(e, DEFAULT_COLOR),
        obstacle_return=e.read_bool("obstacle_return", True),
        ranger_return=e.read_float("ranger_return", 1.0),
        blob_return=e.read_bool("blob_return", True),
        boundary=e.read_bool("boundary", False),
        stack_children=e.read_bool("stack_children", True),
        gui_nose=e.read_bool("gui_nose", False),
        goal=e.read_bool("goal", False),
        **kw,
    )
    _load_body(m, e)
    return m


def _load_body(m: Model, e: Entity) -> None:
    """Blocks, bitmap and boundary, scaled to ``size`` as Stage's BlockGroup does."""
    raw: list[tuple[np.ndarray, float, float, colors.RGBA | None]] = []
    for be in e.children:
        if be.kind != "block":
            continue
        n = be.read_int("points", 0)
        if n < 3:
            raise WorldFileError(be.where("points"), f"a block needs at least 3 points, got {n}")
        pts = []
        for i in range(n):
            key = f"point[{i}]"
            if not be.has(key):
                raise WorldFileError(be.loc, f"block declares {n} points but {key} is missing")
            pts.append(be.read_tuple(key, "ll", (0.0, 0.0)))
        zmin, zmax = be.read_tuple("z", "ll", (0.0, 1.0))
        bc = read_color(be, "red") if (be.has("color") or be.has("color_rgba")) else None
        be.touch("glow")
        raw.append((np.array(pts, dtype=float), zmin, zmax, bc))

    bitmap = e.read_string("bitmap", "")
    seg_px = np.zeros((0, 4))
    if bitmap:
        where = e.where("bitmap").path
        path = find_file(bitmap, where)
        if path is None:
            raise WorldFileError(
                e.where("bitmap"),
                f'cannot open bitmap file "{bitmap}" (looked for {looked_for(bitmap, where)})',
            )
        try:
            mask = geometry.load_bitmap_mask(path)
        except geometry.BitmapError as err:
            raise WorldFileError(e.where("bitmap"), str(err)) from None
        bb = geometry.mask_bbox(mask)
        if bb is not None:
            seg_px = geometry.trace_mask_edges(mask)
            m.bitmap_mask = mask
    noblocks = e.read_bool("noblocks", False)

    if not raw and not seg_px.size:
        if m.kind in BODYLESS_KINDS or noblocks or bitmap:
            _add_boundary(m)
            return
        raw.append((geometry.rect(0.5, 0.5, 1.0, 1.0), 0.0, 1.0, None))  # Stage's default body

    # Bounding box of everything, then scale it onto the model's size (Stage's BlockGroup).
    xs = [p[:, 0] for p, *_ in raw]
    ys = [p[:, 1] for p, *_ in raw]
    if seg_px.size:
        x0, y0, x1, y1 = geometry.mask_bbox(m.bitmap_mask)
        xs.append(np.array([x0, x1]))
        ys.append(np.array([y0, y1]))
    allx, ally = np.concatenate(xs), np.concatenate(ys)
    bx0, bx1, by0, by1 = allx.min(), allx.max(), ally.min(), ally.max()
    bw, bh = max(bx1 - bx0, 1e-9), max(by1 - by0, 1e-9)
    sx, sy = m.size[0] / bw, m.size[1] / bh
    cx, cy = (bx0 + bx1) / 2, (by0 + by1) / 2
    zs = [(z0, z1) for _, z0, z1, _ in raw] or [(0.0, 1.0)]
    bz0, bz1 = min(z[0] for z in zs), max(z[1] for z in zs)
    sz = m.size[2] / max(bz1 - bz0, 1e-9)
    ox, oy, oa = m.origin[0], m.origin[1], m.origin[3]

    def place(px: np.ndarray) -> np.ndarray:
        local = np.column_stack([(px[:, 0] - cx) * sx, (px[:, 1] - cy) * sy])
        return geometry.transform_points(local, (ox, oy, oa))

    for pts, z0, z1, bc in raw:
        m.blocks.append(Block(place(pts), (z0 - bz0) * sz, (z1 - bz0) * sz, bc))
    if seg_px.size:
        a = place(seg_px[:, :2])
        b = place(seg_px[:, 2:])
        m.segments = np.hstack([a, b])
        h, w = m.bitmap_mask.shape
        corners = place(np.array([[0.0, 0.0], [float(w), float(h)]]))
        m.bitmap_extent = (corners[0, 0], corners[0, 1], corners[1, 0], corners[1, 1])
    _add_boundary(m)


def _add_boundary(m: Model) -> None:
    if not m.boundary:
        return
    box = geometry.rect(m.origin[0], m.origin[1], m.size[0], m.size[1])
    if m.origin[3]:
        box = geometry.transform_points(box - m.origin[:2], (m.origin[0], m.origin[1], m.origin[3]))
    m.segments = np.vstack([m.segments, geometry.polygon_edges(box)])


def default_name(parent: Model | None, kind: str, counts: dict) -> str:
    """Stage's token for an unnamed model: ``kind:n`` or ``parent.kind:n``."""
    key = (parent.name if parent else "", kind)
    n = counts.get(key, 0)
    counts[key] = n + 1
    return f"{parent.name}.{kind}:{n}" if parent else f"{kind}:{n}"
