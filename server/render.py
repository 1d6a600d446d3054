"""Pictures of a world: walls, models in their colours, robots with a nose, goal zones, trails.

Drawing lives here, never in the simulation (``sim/`` imports nothing of it). ``draw_world``
puts a world on a matplotlib axes (so trails and experiment figures can reuse it); ``render``
writes a PNG (``zenstage render``); ``Background`` is the Gym envs' ``rgb_array`` frame.
"""

from __future__ import annotations

import math

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402
from matplotlib.patches import Polygon  # noqa: E402

from .sim import geometry  # noqa: E402
from .sim.world import World  # noqa: E402

GOAL_COLOR = (0.1, 0.7, 0.2)
#: Chosen: a block's outline is its own colour times this (a little darker). A black one, as
#: before, was all there was of a door marker (1 cm thick, under a pixel): blue came out as RGB
#: (1, 1, 22). Now (6, 6, 208) in S1's picture.
OUTLINE_SHADE = 0.85


def _nice_length(span: float) -> float:
    """A round scale-bar length of about a fifth of the span (1, 2 or 5 times 10^k)."""
    target = span / 5.0
    k = 10 ** math.floor(math.log10(target))
    for f in (1, 2, 5, 10):
        if f * k >= target * 0.7:
            return f * k
    return 10 * k


def draw_world(ax, world: World, robots: bool = True) -> tuple[float, float, float, float]:
    """Draw the world's static models, goals and (optionally) robots; returns the view box."""
    x0, y0, x1, y1 = world.bounds()
    pad = 0.03 * max(x1 - x0, y1 - y0, 1.0)
    box = (x0 - pad, y0 - pad, x1 + pad, y1 + pad)
    ax.set_facecolor("white")
    for m in world.models:
        if world.root_mover(m) is not None or m.goal:
            continue
        pose, _ = world.frame(m)
        rgb = m.color[:3]
        if m.bitmap_mask is not None and abs(pose[2]) < 1e-9:
            ex = m.bitmap_extent
            ax.imshow(
                np.where(m.bitmap_mask[..., None], np.array(rgb), 1.0),
                origin="lower",
                extent=(pose[0] + ex[0], pose[0] + ex[2], pose[1] + ex[1], pose[1] + ex[3]),
                interpolation="nearest",
                zorder=1,
            )
        elif len(m.segments):
            seg = m.segments
            a = geometry.transform_points(seg[:, :2], pose)
            b = geometry.transform_points(seg[:, 2:], pose)
            ax.add_collection(
                LineCollection(np.stack([a, b], axis=1), colors=[rgb], linewidths=1.0, zorder=2)
            )
        if m.boundary and m.bitmap_mask is not None:
            edges = m.segments[-4:]
            a = geometry.transform_points(edges[:, :2], pose)
            b = geometry.transform_points(edges[:, 2:], pose)
            ax.add_collection(LineCollection(np.stack([a, b], axis=1), colors=[rgb], zorder=2))
        for blk in m.blocks:
            c = blk.color or m.color
            pts = geometry.transform_points(blk.points, pose)
            edge = tuple(OUTLINE_SHADE * x for x in c[:3])
            ax.add_patch(Polygon(pts, closed=True, fc=c[:3], ec=edge, lw=0.5, alpha=c[3], zorder=3))
    for m, polys in world.goals:
        for poly in polys:
            ax.add_patch(
                Polygon(
                    poly,
                    closed=True,
                    fc=(*GOAL_COLOR, 0.25),
                    ec=GOAL_COLOR,
                    lw=1.5,
                    hatch="//",
                    zorder=2,
                )
            )
        c = np.vstack(polys).mean(axis=0)
        ax.text(
            c[0],
            c[1],
            f"goal\n{m.name}",
            ha="center",
            va="center",
            fontsize=7,
            color="darkgreen",
            zorder=4,
        )
    if robots:
        for r in world.positions:
            draw_robot(ax, world, r)
    ax.set_xlim(box[0], box[2])
    ax.set_ylim(box[1], box[3])
    ax.set_aspect("equal")
    return box


def draw_robot(ax, world: World, robot, pose=None) -> None:
    """A robot's body (and its children's) at ``pose`` (default: now), with a nose and name."""
    rp = tuple(world.poses[robot.slot]) if pose is None else pose
    parts = [robot] + robot.descendants()
    for m in parts:
        rel, _ = world.frame(m)
        p = geometry.compose(rp, rel) if m is not robot else rp
        for blk in m.blocks:
            c = blk.color or m.color
            pts = geometry.transform_points(blk.points, p)
            ax.add_patch(Polygon(pts, closed=True, fc=c[:3], ec="black", lw=0.6, zorder=5))
    reach = max(float(robot.size[0]) / 2 + abs(float(robot.origin[0])), 0.05)
    nose = (rp[0] + reach * math.cos(rp[2]), rp[1] + reach * math.sin(rp[2]))
    ax.plot([rp[0], nose[0]], [rp[1], nose[1]], color="black", lw=1.2, zorder=6)
    ax.annotate(
        robot.name, (rp[0], rp[1]), xytext=(6, 6), textcoords="offset points", fontsize=7, zorder=7
    )


def draw_sensors(ax, world: World) -> None:
    """Every sensor array's rays as it last cast them, by the array's drawer (``DRAWERS``)."""
    for kind, array in world.sensors.arrays.items():
        draw = DRAWERS.get(kind, draw_rays)
        if draw is not None and array.last_rays is not None:
            draw(ax, world, array)


def draw_rays(ax, world: World, array) -> None:
    """Rays to what they hit (rangers, bumpers and any kind without a drawer of its own)."""
    ox, oy, ang, d = array.last_rays
    ends = np.column_stack([ox + np.cos(ang) * d, oy + np.sin(ang) * d])
    starts = np.column_stack([ox, oy])
    ax.add_collection(
        LineCollection(
            np.stack([starts, ends], axis=1), colors=[(0.1, 0.3, 1.0, 0.35)], lw=0.6, zorder=4
        )
    )
    hit = d < array.length - 1e-9
    ax.scatter(ends[hit, 0], ends[hit, 1], s=3, color=(0.1, 0.3, 1.0), zorder=4)


def draw_blobs(ax, world: World, ba) -> None:
    """A blobfinder's field of view and the columns that see each blob, in its colour."""
    ox, oy, ang, d = ba.last_rays
    for m, (a, n), blobs in zip(ba.models, ba.rows, ba.blobs, strict=True):
        for edge in (a, a + n - 1):
            ax.plot(
                [ox[edge], ox[edge] + np.cos(ang[edge]) * m.range],
                [oy[edge], oy[edge] + np.sin(ang[edge]) * m.range],
                color="orange",
                lw=0.6,
                ls="--",
                zorder=4,
            )
        for b in blobs:
            cols = a + (m.width - 1 - np.arange(b.left, b.right + 1))
            ex = ox[cols] + np.cos(ang[cols]) * d[cols]
            ey = oy[cols] + np.sin(ang[cols]) * d[cols]
            rgb = (
                (b.color >> 16 & 255) / 255,
                (b.color >> 8 & 255) / 255,
                (b.color & 255) / 255,
            )
            ax.plot(ex, ey, color=rgb, lw=4, alpha=0.8, zorder=6)
            ax.plot([ox[cols[0]], ex.mean()], [oy[cols[0]], ey.mean()], color=rgb, lw=0.8, zorder=6)


#: How each sensing kind is drawn (kinds not named get ``draw_rays``; None: not drawn here,
#: as cameras, whose images go in insets).
DRAWERS = {"blobfinder": draw_blobs, "camera": None}


def draw_camera_insets(fig, world: World, max_insets: int = 2) -> None:
    """Each camera's current image in a corner of the figure."""
    for k, m in enumerate(world.cameras[:max_insets]):
        img = world.image(m)
        w = 0.22
        h = w * img.shape[0] / img.shape[1] * fig.get_figwidth() / fig.get_figheight()
        ax = fig.add_axes((0.98 - w, 0.97 - h - k * (h + 0.03), w, h))
        ax.imshow(img, interpolation="nearest")
        ax.set_xticks([])
        ax.set_yticks([])
        ax.set_title(f"camera {m.name}", fontsize=7)


def draw_scale_bar(ax, box) -> None:
    span = box[2] - box[0]
    length = _nice_length(span)
    x = box[0] + 0.04 * span
    y = box[1] + 0.04 * (box[3] - box[1])
    ax.plot([x, x + length], [y, y], color="black", lw=3, solid_capstyle="butt", zorder=8)
    label = f"{length:g} m" if length >= 1 else f"{length * 100:g} cm"
    ax.text(x + length / 2, y, label, ha="center", va="bottom", fontsize=8, zorder=8)


def draw_trail(ax, path: np.ndarray, color: str = "tab:blue", lw: float = 1.5) -> None:
    """A robot's path (rows x, y[, yaw]) with its start and end marked, and a legend."""
    ax.plot(path[:, 0], path[:, 1], color=color, lw=lw, zorder=6, label="trail")
    ax.plot(*path[0, :2], "o", color="tab:green", zorder=7, label="start")
    ax.plot(*path[-1, :2], "s", color="tab:red", zorder=7, label="end")


def figure_for(box, size_in: float = 7.0):
    w, h = box[2] - box[0], box[3] - box[1]
    aspect = h / w if w > 0 else 1.0
    fig, ax = plt.subplots(figsize=(size_in, max(2.0, size_in * aspect)))
    return fig, ax


def render(
    world: World, out: str, title: str | None = None, dpi: int = 120, sensors: bool = False
) -> None:
    """Write a PNG of the world as it is now (with sensor rays, blobs and camera insets)."""
    box = world.bounds()
    fig, ax = figure_for(box)
    box = draw_world(ax, world)
    draw_scale_bar(ax, box)
    if sensors:
        draw_sensors(ax, world)
    ax.set_title(title or f"{world.name}  (t = {world.time:.1f} s)", fontsize=10)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    fig.tight_layout()
    if sensors:
        draw_camera_insets(fig, world)
    fig.savefig(out, dpi=dpi)
    plt.close(fig)


class Background:
    """A world's static picture, drawn once, as an RGB array; :meth:`frame` adds the robots.

    For ``render_mode="rgb_array"`` (the Gymnasium environment): matplotlib draws the walls,
    floorplans and goals once, OpenCV the robots each frame (a few polygons on a copy).
    """

    def __init__(self, world: World, px_per_m: float = 40.0, max_px: int = 800) -> None:
        x0, y0, x1, y1 = world.bounds()
        pad = 0.03 * max(x1 - x0, y1 - y0, 1.0)
        self.box = (x0 - pad, y0 - pad, x1 + pad, y1 + pad)
        w_m, h_m = self.box[2] - self.box[0], self.box[3] - self.box[1]
        self.scale = min(px_per_m, max_px / max(w_m, h_m))
        wpx, hpx = max(int(round(w_m * self.scale)), 8), max(int(round(h_m * self.scale)), 8)
        dpi = 100
        fig = plt.figure(figsize=(wpx / dpi, hpx / dpi), dpi=dpi)
        ax = fig.add_axes((0, 0, 1, 1))
        draw_world(ax, world, robots=False)
        ax.set_xlim(self.box[0], self.box[2])
        ax.set_ylim(self.box[1], self.box[3])
        ax.set_axis_off()
        fig.canvas.draw()
        self.image = np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()
        plt.close(fig)
        _, templates = world.scene.ray_segments()
        self._outlines = {
            r.name: templates.edges[templates.slot == r.slot] for r in world.positions
        }

    def to_px(self, pts: np.ndarray) -> np.ndarray:
        h, w = self.image.shape[:2]
        sx = w / (self.box[2] - self.box[0])
        sy = h / (self.box[3] - self.box[1])
        px = np.column_stack([(pts[:, 0] - self.box[0]) * sx, h - (pts[:, 1] - self.box[1]) * sy])
        return np.round(px).astype(np.int32)

    def frame(self, world: World) -> np.ndarray:
        """The background with every robot drawn where it is now (H x W x 3, uint8)."""
        import cv2

        img = self.image.copy()
        for r in world.positions:
            edges = self._outlines.get(r.name)
            if edges is None or not len(edges):
                continue
            pose = tuple(world.poses[r.slot])
            a = self.to_px(geometry.transform_points(edges[:, :2], pose))
            b = self.to_px(geometry.transform_points(edges[:, 2:], pose))
            color = tuple(int(255 * c) for c in r.color[:3])
            for p, q in zip(a, b, strict=True):
                cv2.line(img, tuple(map(int, p)), tuple(map(int, q)), color, 2, cv2.LINE_AA)
            nose = self.to_px(geometry.transform_points(np.array([[0.0, 0.0], [0.25, 0.0]]), pose))
            cv2.line(img, tuple(map(int, nose[0])), tuple(map(int, nose[1])), (0, 0, 0), 1)
        return img
