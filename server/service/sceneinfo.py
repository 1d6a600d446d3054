"""What a viewer needs to draw a world, once per layout: zenstage's ``sim/req/scene`` answer.

Walls and floorplans as the ray caster sees them (static segments, with colours), goal zones,
the world's name and bounds, and per robot its outline and where each ranger reading's ray
starts and points, all in the robot's frame. A viewer combines them with each step's data.
Plain values only (lists of floats), so the answer is msgpack on the wire (``proxies/wire.py``).
"""

from __future__ import annotations

import numpy as np

from ..sim.world import World


def _ranger_rays(arr, k: int) -> list[list[float]]:
    """(x, y, heading, max range) in the robot frame of each reading of ranger ``k``: one ray
    per sample of a laser, the middle sample's ray of each sensor otherwise."""
    s0, ns, r0, nr, laser = arr.layout[k]
    if laser:
        rows = list(range(r0, r0 + nr))
    else:
        rows = []
        for s in range(s0, s0 + ns):
            mine = np.flatnonzero(arr.sensor_of == s)
            rows.append(int(mine[len(mine) // 2]))
    return [[*map(float, arr.local[r]), float(arr.length[r])] for r in rows]


def scene_dict(w: World, devices: dict[str, list]) -> dict:
    """The scene of ``w``'s current layout; ``devices`` is robot -> its served devices."""
    static, templates = w.scene.ray_segments()
    robots = {}
    rangers = w.sensors.arrays.get("ranger")
    for name, devs in devices.items():
        slot = w.robots[name].slot
        own = templates.slot == slot
        entry: dict = {
            "outline": templates.edges[own].tolist(),
            "color": [float(c) for c in w.robots[name].color[:3]],
            "rangers": {},
        }
        for d in devs:
            if d.interface == "ranger" and rangers is not None and d.model in rangers.models:
                k = rangers.models.index(d.model)
                entry["rangers"][str(d.index)] = _ranger_rays(rangers, k)
        robots[name] = entry
    return {
        "world": w.name,
        "bounds": [float(v) for v in w.bounds()],
        "walls": static.edges.tolist(),
        "wall_colors": static.color[:, :3].tolist(),
        "goals": [[p.tolist() for p in polys] for _, polys in w.goals],
        "robots": robots,
    }
