"""Stage's ``position`` model: a mobile base with diff / omni / car drive and odometry.

Semantics follow ``libstage/model_position.cc``: the commanded velocity is converted by the
drive mode, clamped to ``velocity_bounds`` and applied as a first-order step in the robot frame
each ``interval_sim`` (``newpose = pose + v*dt`` rotated by the current heading). Position
control (``GoTo``) uses Stage's fixed gains. Localization is ``gps`` (the true pose) or ``odom``
(velocities integrated with a constant error drawn once, uniform in [-E/2, E/2]).

:class:`PositionArray` does this for every position model at once with numpy, so a thousand
robots cost a handful of array operations per step. Collision checking is not done here: the
world proposes these poses to the physics, which refuses overlapping moves.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ...casters import trig
from ...casters.jit import njit
from ..worldfile import Entity, WorldFileError
from .model import Model

DRIVES = ("diff", "omni", "car")
LOCALIZATIONS = ("gps", "odom")
#: Stage's defaults (model_position.cc doc block), angles in radians.
DEFAULT_VELOCITY_BOUNDS = (-1.0, 1.0, -1.0, 1.0, -1.0, 1.0, -math.pi / 2, math.pi / 2)
DEFAULT_ODOM_ERROR = (0.03, 0.03, 0.0, 0.05)
#: Stage's position-control constants (ModelPosition::Update, CONTROL_POSITION).
GOTO_MAX_SPEED_X = 0.4  # m/s
GOTO_MAX_SPEED_Y = 0.4  # m/s
GOTO_MAX_SPEED_A = 1.0  # rad/s
GOTO_CLOSE_ENOUGH = 0.02  # m
GOTO_HEADING_TOLERANCE = math.pi / 16  # rad: drive forward only when pointing this well

CONTROL_VELOCITY = 0
CONTROL_POSITION = 1


def clip_ufunc():
    """numpy's ``clip`` ufunc, which ``np.clip`` hands float arrays to, without np.clip's
    Python wrapper: the same values, a few microseconds less a step. Private in numpy 2
    (``numpy._core.umath.clip``), so kept here alone, and ``tests/test_private_apis.py`` fails
    if a numpy moves it; ``np.clip`` then."""
    try:
        from numpy._core.umath import clip
    except ImportError:  # pragma: no cover - another numpy layout
        return np.clip
    return clip


_clip = clip_ufunc()


@njit(cache=True)
def _propose(poses, cmd, keep, vmin, vmax, dt, vel, out):  # pragma: no cover - compiled
    """:meth:`PositionArray.propose` without car-like drives, in one call and in numpy's
    order of operations: ``vel = clip(cmd * keep, vmin, vmax)`` (numpy's clip: a NaN stays,
    the bound where ``x > lo`` / ``x < hi`` fails), then ``trig.advance`` by ``vel * dt``."""
    for i in range(poses.shape[0]):
        for j in range(3):
            x = cmd[i, j] * keep[i, j]
            if not math.isnan(x):
                x = x if x > vmin[i, j] else vmin[i, j]
                x = x if x < vmax[i, j] else vmax[i, j]
            vel[i, j] = x
        dx, dy, da = vel[i, 0] * dt, vel[i, 1] * dt, vel[i, 2] * dt
        a = poses[i, 2]
        c, s = math.cos(a), math.sin(a)
        out[i, 0] = poses[i, 0] + dx * c - dy * s
        out[i, 1] = poses[i, 1] + dx * s + dy * c
        na = a + da
        out[i, 2] = math.atan2(math.sin(na), math.cos(na))


@dataclass
class PositionModel(Model):
    drive: str = "diff"
    localization: str = "gps"
    velocity_bounds: tuple = DEFAULT_VELOCITY_BOUNDS
    odom_error: tuple = DEFAULT_ODOM_ERROR
    wheelbase: float = 1.0
    initial_velocity: tuple = (0.0, 0.0, 0.0)
    wheels: WheelGeometry | None = None  # set when the model offers a diffwheels interface
    slot: int = -1  # row in the PositionArray


@dataclass(frozen=True)
class WheelGeometry:
    """zenstage's differential-wheels extension (the Webots e-puck's wheel interface).

    ``wheel_radius`` and ``axle_length`` in metres, ``wheel_step`` the angle of one encoder
    step (rad; the e-puck's psi = 0.00683 rad), ``wheel_speed_max`` in steps/s.
    """

    radius: float
    axle: float
    step: float
    speed_max: float

    def to_velocity(self, left: float, right: float) -> tuple[float, float]:
        """Wheel speeds (steps/s) -> forward speed (m/s) and turn rate (rad/s)."""
        left = max(-self.speed_max, min(self.speed_max, left))
        right = max(-self.speed_max, min(self.speed_max, right))
        v = self.step * self.radius * (left + right) / 2.0
        w = self.step * self.radius * (right - left) / self.axle
        return v, w


def load_position(e: Entity, m: PositionModel) -> None:
    """Read the position-specific properties into ``m``."""
    drive = e.read_string("drive", "diff")
    if drive not in DRIVES:
        raise WorldFileError(
            e.where("drive"), f'drive must be "diff", "omni" or "car", got "{drive}"'
        )
    loc = e.read_string("localization", "gps")
    if loc not in LOCALIZATIONS:
        raise WorldFileError(
            e.where("localization"), f'localization must be "gps" or "odom", got "{loc}"'
        )
    m.drive, m.localization = drive, loc
    m.velocity_bounds = e.read_tuple("velocity_bounds", "llllllaa", DEFAULT_VELOCITY_BOUNDS)
    vb = m.velocity_bounds
    for i in range(0, 8, 2):
        if vb[i] > vb[i + 1]:
            raise WorldFileError(
                e.where("velocity_bounds"),
                "velocity_bounds must be [min max] pairs with min <= max",
            )
    m.odom_error = e.read_tuple("odom_error", "llla", DEFAULT_ODOM_ERROR)
    m.wheelbase = e.read_length("wheelbase", 1.0)
    vx, vy, _vz, va = e.read_tuple("velocity", "llla", (0.0, 0.0, 0.0, 0.0))
    m.initial_velocity = (vx, vy, va)
    if e.has("wheel_radius") or e.has("axle_length"):
        r = e.read_length("wheel_radius", 0.0)
        axle = e.read_length("axle_length", 0.0)
        if r <= 0 or axle <= 0:
            raise WorldFileError(
                e.where("wheel_radius"), "diffwheels need wheel_radius > 0 and axle_length > 0 (m)"
            )
        step = e.read_float("wheel_step", 2 * math.pi / 1000)
        vmax = e.read_float("wheel_speed_max", 1000.0)
        if step <= 0 or vmax <= 0:
            raise WorldFileError(
                e.where("wheel_step"), "wheel_step (rad) and wheel_speed_max (steps/s) must be > 0"
            )
        m.wheels = WheelGeometry(r, axle, step, vmax)
    # Read but unused: Stage 4 ignores localization_origin in gps mode (rtv/Stage#36) and
    # its diff drive applies velocity commands without acceleration limits.
    e.touch("localization_origin", "acceleration_bounds")


class PositionArray:
    """Kinematic state of all position models, one row each."""

    def __init__(self, models: list[PositionModel]) -> None:
        n = len(models)
        self.models = models
        for i, m in enumerate(models):
            m.slot = i
        self.drive = np.array([DRIVES.index(m.drive) for m in models], dtype=np.int8)
        self.odom = np.array([m.localization == "odom" for m in models], dtype=bool)
        self._any_odom = bool(self.odom.any())
        vb = np.array([m.velocity_bounds for m in models], dtype=float).reshape(n, 8)
        self.vmin = np.ascontiguousarray(vb[:, [0, 2, 6]])  # C order: one kernel type
        self.vmax = np.ascontiguousarray(vb[:, [1, 3, 7]])
        self.wheelbase = np.array([m.wheelbase for m in models], dtype=float)
        self.cmd = np.zeros((n, 3))  # goal velocity (x, y, a) in the robot frame
        self.goal = np.zeros((n, 3))  # goal pose for position control
        self.control = np.zeros(n, dtype=np.int8)
        self._goto = False
        self.vel = np.zeros((n, 3))  # velocity applied in the last step
        self.est = np.zeros((n, 3))  # odometry / gps pose estimate
        self.odom_err = np.zeros((n, 3))
        self.stall = np.zeros(n, dtype=bool)
        self.collisions = np.zeros(n, dtype=np.int64)
        self.stall_steps = np.zeros(n, dtype=np.int64)  # steps the current stall has lasted
        self.encoders = np.zeros((n, 2))  # wheel positions (steps), diffwheels models only
        self.wheel_cmd = np.zeros((n, 2))  # commanded wheel speeds (steps/s)
        self._wheeled = [i for i, m in enumerate(models) if m.wheels is not None]
        self._car = self.drive == DRIVES.index("car")
        self._any_car = bool(self._car.any())
        self._keep = np.ones((n, 3))
        self._keep[(self.drive == DRIVES.index("diff")) | self._car, 1] = 0.0

    def reset(self, poses: np.ndarray, rngs: list[np.random.Generator]) -> None:
        """Initial state: commands from the world file, odometry at the start pose."""
        for i, m in enumerate(self.models):
            self.cmd[i] = m.initial_velocity
            e = np.array(m.odom_error, dtype=float)[[0, 1, 3]]
            self.odom_err[i] = rngs[i].uniform(-e / 2, e / 2) if np.any(e) else 0.0
        self.control[:] = CONTROL_VELOCITY
        self._goto = False  # no GoTo since the reset: no position control to run
        self.goal[:] = 0.0
        self.vel[:] = 0.0
        self.est[:] = poses
        self.stall[:] = False
        self.collisions[:] = 0
        self.stall_steps[:] = 0
        self.encoders[:] = 0.0
        self.wheel_cmd[:] = 0.0

    def set_speed(self, i: int, vx: float, vy: float, va: float) -> None:
        self.cmd[i] = (vx, vy, va)
        self.control[i] = CONTROL_VELOCITY

    def set_wheels(self, i: int, left: float, right: float) -> None:
        """Differential-wheels command in steps/s (clamped to wheel_speed_max)."""
        g = self.models[i].wheels
        if g is None:
            raise ValueError(f'robot "{self.models[i].name}" has no diffwheels')
        left = max(-g.speed_max, min(g.speed_max, float(left)))
        right = max(-g.speed_max, min(g.speed_max, float(right)))
        self.wheel_cmd[i] = (left, right)
        v, w = g.to_velocity(left, right)
        self.set_speed(i, v, 0.0, w)

    def goto(self, i: int, x: float, y: float, a: float) -> None:
        self.goal[i] = (x, y, a)
        self.control[i] = CONTROL_POSITION
        self._goto = True

    def set_odometry(self, i: int, x: float, y: float, a: float) -> None:
        self.est[i] = (x, y, a)

    def _position_control(self) -> None:
        """Stage's GoTo controller turns goal poses into velocity commands."""
        idx = np.nonzero(self.control == CONTROL_POSITION)[0]
        for i in idx:
            ex, ey = self.goal[i, 0] - self.est[i, 0], self.goal[i, 1] - self.est[i, 1]
            ea = math.remainder(self.goal[i, 2] - self.est[i, 2], math.tau)
            dist = math.hypot(ex, ey)
            if self.drive[i] == DRIVES.index("omni"):
                c, s = math.cos(self.est[i, 2]), math.sin(self.est[i, 2])
                vx = float(np.clip(ex * c + ey * s, -GOTO_MAX_SPEED_X, GOTO_MAX_SPEED_X))
                vy = float(np.clip(-ex * s + ey * c, -GOTO_MAX_SPEED_Y, GOTO_MAX_SPEED_Y))
                va = float(np.clip(ea, -GOTO_MAX_SPEED_A, GOTO_MAX_SPEED_A))
            elif dist > GOTO_CLOSE_ENOUGH:
                bearing = math.remainder(math.atan2(ey, ex) - self.est[i, 2], math.tau)
                va = float(np.clip(bearing, -GOTO_MAX_SPEED_A, GOTO_MAX_SPEED_A))
                vx = min(dist, GOTO_MAX_SPEED_X) if abs(bearing) < GOTO_HEADING_TOLERANCE else 0.0
                vy = 0.0
            else:
                vx, vy = 0.0, 0.0
                va = float(np.clip(ea, -GOTO_MAX_SPEED_A, GOTO_MAX_SPEED_A))
            self.cmd[i] = (vx, vy, va)

    def propose(self, poses: np.ndarray, dt: float) -> np.ndarray:
        """Velocities for this step and the poses (N, 3) they lead to, collisions ignored."""
        if self._position_controlled:
            self._position_control()
        if not self._any_car:  # velocities to poses in one compiled call
            self.vel = np.empty_like(self.cmd)
            out = np.empty((len(poses), 3))
            _propose(np.ascontiguousarray(poses, dtype=float), self.cmd, self._keep, self.vmin,
                     self.vmax, dt, self.vel, out)  # fmt: skip
            return out
        v = self.cmd * self._keep  # diff drive: no sideways speed
        if self._any_car:
            car = self._car
            speed, steer = self.cmd[car, 0], self.cmd[car, 2]
            cos_steer, sin_steer = trig.cos_sin(steer)
            v[car, 0] = speed * cos_steer
            v[car, 1] = 0.0
            v[car, 2] = speed * sin_steer / self.wheelbase[car]
        _clip(v, self.vmin, self.vmax, out=v)
        self.vel = v
        d = v * dt
        # the C library's trig, not numpy's (whose kernels change with the CPU: casters/trig.py)
        if len(poses) == 1:  # one robot: the same operations on floats
            (px, py, pa), (dx, dy, da) = poses.tolist()[0], d.tolist()[0]
            c, s = math.cos(pa), math.sin(pa)
            na = pa + da
            heading = math.atan2(math.sin(na), math.cos(na))
            return np.array([[px + dx * c - dy * s, py + dx * s + dy * c, heading]])
        out = np.empty_like(poses, dtype=float)
        trig.advance(np.ascontiguousarray(poses, dtype=float), d, out)
        return out

    @property
    def _position_controlled(self) -> bool:
        return self._goto and bool(self.control.any())

    def localize(self, poses: np.ndarray, dt: float) -> None:
        """Update the pose estimate after the move (Stage's odometry integration).

        Odometry and wheel encoders integrate the commanded motion, also while stalled (the
        wheels turn against the obstacle), as Stage's odometry does.
        """
        for i in self._wheeled:
            g = self.models[i].wheels
            v, w = self.vel[i, 0], self.vel[i, 2]
            half = w * g.axle / 2.0
            self.encoders[i, 0] += (v - half) / (g.radius * g.step) * dt
            self.encoders[i, 1] += (v + half) / (g.radius * g.step) * dt
        if not self._any_odom:  # gps everywhere (the usual case): the estimate is the pose
            self.est[:] = poses
            return
        gps = ~self.odom
        self.est[gps] = poses[gps]
        o = self.odom
        d = self.vel[o] * dt * (1.0 + self.odom_err[o])
        a = trig.wrap(self.est[o, 2] + d[:, 2])
        c, s = trig.cos_sin(a)
        self.est[o, 0] += d[:, 0] * c - d[:, 1] * s
        self.est[o, 1] += d[:, 0] * s + d[:, 1] * c
        self.est[o, 2] = a
