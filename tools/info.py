"""``zenstage info WORLD``: each robot's devices as a controller sees them, from the world file.

    zenstage info worlds/s1.world [--seed N]

For every robot: its Player devices in the order the server numbers them (``position2d:0``,
``ranger:0`` ...: ``server/service/devices.py``), and for each what a controller needs to read
it: a ranger's elements with their index, pose on the ranger (what
``RangerProxy.GetElementPose(i)`` gives, here in degrees) and which way each looks; a
blobfinder's image, field of view and colour channels (a blob's ``id``); a camera's image; the
base's body, turning point and speed limits. ``docs/controllers.md`` shows it for the bundled
robots and says what the numbers mean.
"""

from __future__ import annotations

import argparse
import math
import sys

#: A heading (deg, anticlockwise from the robot's forward axis) -> the way it looks.
LOOKS = ((22.5, "front"), (67.5, "front-left"), (112.5, "left"), (157.5, "rear-left"))


def looks(heading_deg: float) -> str:
    """The way a sensor at ``heading_deg`` looks: front, front-left, left ... rear."""
    a = (heading_deg + 180.0) % 360.0 - 180.0
    for limit, word in LOOKS:
        if abs(a) <= limit:
            return word if a >= 0 or word == "front" else word.replace("left", "right")
    return "rear"


def _deg(rad: float) -> float:
    return math.degrees(rad) + 0.0  # no "-0.0"


def _at(pose) -> str:
    return f"x {pose[0]:.3f} y {pose[1]:.3f} m, heading {_deg(pose[-1]):.1f} deg"


def _position(m) -> list[str]:
    vb = m.velocity_bounds
    lines = [f"body {m.size[0]:.3f} x {m.size[1]:.3f} x {m.size[2]:.3f} m (length, width, height)"]
    if m.blocks:
        import numpy as np

        pts = np.vstack([b.points for b in m.blocks])
        (x0, y0), (x1, y1) = pts.min(axis=0), pts.max(axis=0)
        lines.append(
            f"around the pose (the turning point): x {x0:.3f} to {x1:.3f}, y {y0:.3f} to "
            f"{y1:.3f} m; a turn on the spot sweeps a radius of {np.hypot(*pts.T).max():.3f} m"
        )
    lines.append(
        f"drive {m.drive}, localization {m.localization}; SetSpeed x {vb[0]:.2f} to {vb[1]:.2f} "
        f"m/s, yaw {_deg(vb[6]):.1f} to {_deg(vb[7]):.1f} deg/s"
    )
    return lines


def _diffwheels(m) -> list[str]:
    g = m.wheels
    return [
        f"wheel radius {g.radius:.4f} m, axle {g.axle:.4f} m, one step {g.step:.5f} rad, "
        f"at most {g.speed_max:g} steps/s a wheel"
    ]


def _ranger(m) -> list[str]:
    s = m.sensors
    lines = [f"{len(s)} element{'s' * (len(s) != 1)}, the ranger at {_at(m.pose)} on its parent"]
    if len(s) == 1 and s[0].samples > 1:  # a laser: one reading per ray
        half = _deg(s[0].fov) / 2
        lines.append(
            f"one reading per ray: {s[0].samples} ranges (m), bearings {-half:.1f} to {half:.1f} "
            "deg in index order (RangerProxy.GetBearing(i))"
        )
    elif s and s[0].lookup is not None:
        t = s[0].lookup
        lines.append(
            f"raw values, higher = closer: {t[0, 1]:g} at {t[0, 0]:g} m ... {t[-1, 1]:g} at "
            f"{t[-1, 0]:g} m and beyond (element 0's lookup table)"
        )
    else:
        lines.append(f"one range (m) per element, from its pose: the {s[0].reduce} of its rays")
    lines.append("   i       x m      y m  heading  fov deg  range m  rays  looks")
    for i, e in enumerate(s):
        h = _deg(e.pose[3])
        reach = f"{e.range_min:g}-{e.range_max:g}"
        lines.append(
            f"{i:4d} {e.pose[0]:9.3f} {e.pose[1]:8.3f} {h:8.1f} {_deg(e.fov):8.1f} {reach:>8} "
            f"{e.samples:5d}  {looks(h)}"
        )
    return lines


def _blobfinder(m) -> list[str]:
    from ..server.sim.colors import pack_rgb

    chans = ", ".join(
        f"id {i} {n} (0x{pack_rgb(c):06x})"
        for i, (n, c) in enumerate(zip(m.channel_names, m.channels, strict=True))
    )
    return [
        f"image {m.width} x {m.height} px, fov {_deg(m.fov):.1f} deg, pan {_deg(m.pan):.1f} deg, "
        f"range {m.range:g} m, at {_at(m.pose)}",
        f"colours: {chans or 'any (no colors given)'}",
    ]


def _camera(m) -> list[str]:
    return [
        f"image {m.width} x {m.height} px RGB, fov {_deg(m.hfov):.1f} x {_deg(m.vfov):.1f} deg, "
        f"range {m.range_min:g}-{m.range_max:g} m, pan {_deg(m.pan):.1f} tilt "
        f"{_deg(m.tilt):.1f} deg, at {_at(m.pose)}"
    ]


def _bumper(m) -> list[str]:
    lines = [f"{len(m.bumpers)} bumpers, at {_at(m.pose)} on its parent"]
    for i, b in enumerate(m.bumpers):
        lines.append(f"{i:4d} {_at(b.pose)}, length {b.length:.3f} m, {looks(_deg(b.pose[3]))}")
    return lines


DESCRIBE = {
    "position2d": _position,
    "diffwheels": _diffwheels,
    "ranger": _ranger,
    "blobfinder": _blobfinder,
    "camera": _camera,
    "bumper": _bumper,
}


def describe(world) -> list[str]:
    """The lines ``zenstage info`` prints for a loaded World."""
    from ..server.service.devices import DeviceServer

    dev = DeviceServer(world, world.name)
    n = len(world.robots)
    out = [
        f'"{world.name}", {n} robot{"s" * (n != 1)}, a step is {world.interval_sim:g} s of sim '
        f"time, quit_time {world.quit_time:g} s (0: none)"
    ]
    for name, devices in dev.by_robot.items():
        r = world.robots[name]
        p = world.poses[r.slot]
        out.append(f"robot {name} ({r.entity.declared}) at x {p[0]:.2f} y {p[1]:.2f} m, "
                   f"heading {_deg(p[2]):.1f} deg")  # fmt: skip
        for d in devices:
            m = d.model
            title = f"{d.address} {m.entity.declared or type(m).__name__}"
            body = DESCRIBE.get(d.interface, lambda m: [])(m)
            out.append(f"  {title}: {body[0]}" if body else f"  {title}")
            out += [f"      {line}" for line in body[1:]]
    return out


def main(args: argparse.Namespace) -> int:
    """The ``zenstage info`` entry (options in ``tools/commands.py``)."""
    from ..server.sim import world as world_mod

    w = world_mod.load(args.world, args.seed)
    for warning in w.wf.warnings:
        print(warning, file=sys.stderr)
    print(f"{args.world}: " + "\n".join(describe(w)))
    return 0
