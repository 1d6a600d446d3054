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

import math
from dataclasses import dataclass, field

import numpy as np

from ...casters.jit import njit
from ...casters.protocol import Caster
from ...casters.raycast import RANGER, Hits, Rays, place_rays, ray_fan
from .. import geometry
from ..worldfile import Entity, WorldFileError
from .array import FirstHitArray, Mount
from .model import Model

#: Stage's sensor defaults (model_ranger.cc): fov in radians.
SENSOR_DEFAULT_SIZE = (0.02, 0.02, 0.02)
SENSOR_DEFAULT_RANGE = (0.0, 5.0)
SENSOR_DEFAULT_FOV = 0.1
SENSOR_DEFAULT_COLOR = (0.0, 0.0, 1.0, 0.15)
REDUCTIONS = ("nearest", "mean", "first")
#: More rays per sensor than any real device has; beyond this a world file is a typo.
MAX_SAMPLES = 100_000


#: numpy's pairwise summation adds a row of up to this many values in one unrolled block;
#: the compiled mean repeats that order exactly up to it (a longer "mean" sensor: numpy's)
PAIRWISE_BLOCK = 128


@njit(cache=True)
def _reduce_samples(v, seg, ret, pad, counts, reduce, is_lookup, single, out):  # pragma: no cover
    """Every sensor's reading from its samples in one compiled call, bit for bit what the
    numpy reduction (:meth:`RangerArray.reduce_numpy`) gives: each ray's intensity (its
    segment's ``ranger_return``, 0 on a miss); per sensor ``nearest`` (numpy's ``argmin``: the
    first least range, or the first largest raw value of a lookup table; the first NaN if any),
    ``mean`` (NaN as 0, summed in numpy's pairwise order: at most ``PAIRWISE_BLOCK`` samples)
    or ``first``; with one sample per sensor (``single``), the sample.
    Fills ``out``: (ray intensities (rays,), sensor values, sensor intensities (sensors,)),
    the caller's arrays (one made in Python is cheaper than one handed back)."""
    inten, values, intensity = out
    n = v.shape[0]
    for r in range(n):
        inten[r] = ret[seg[r]] if seg[r] >= 0 else 0.0
    k_n = pad.shape[0]
    bufs = (np.empty(pad.shape[1]), np.empty(pad.shape[1]))
    sums = np.empty(2)
    for k in range(k_n):
        c = counts[k]
        if single or reduce[k] == 2:  # first
            values[k] = v[pad[k, 0]]
            intensity[k] = inten[pad[k, 0]]
        elif reduce[k] == 0:  # nearest
            sign = -1.0 if is_lookup[k] else 1.0
            best = pad[k, 0]
            for j in range(1, c):
                if math.isnan(v[best]):
                    break
                q = pad[k, j]
                if math.isnan(v[q]) or sign * v[q] < sign * v[best]:
                    best = q
            values[k] = v[best]
            intensity[k] = inten[best]
        else:  # mean: numpy's nansum / count, and sum / count
            for j in range(c):
                x = v[pad[k, j]]
                bufs[0][j] = 0.0 if math.isnan(x) else x
                bufs[1][j] = inten[pad[k, j]]
            for w in range(2):
                a = bufs[w]
                if c < 8:
                    res = 0.0
                    for i in range(c):
                        res += a[i]
                else:  # eight running sums, paired, then the rest (numpy's pairwise_sum)
                    r0, r1, r2, r3, r4, r5, r6, r7 = a[0], a[1], a[2], a[3], a[4], a[5], a[6], a[7]
                    i = 8
                    while i < c - c % 8:
                        r0 += a[i]
                        r1 += a[i + 1]
                        r2 += a[i + 2]
                        r3 += a[i + 3]
                        r4 += a[i + 4]
                        r5 += a[i + 5]
                        r6 += a[i + 6]
                        r7 += a[i + 7]
                        i += 8
                    res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
                    while i < c:
                        res += a[i]
                        i += 1
                sums[w] = res
            values[k] = sums[0] / c
            intensity[k] = sums[1] / c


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
    if samples > MAX_SAMPLES:
        raise WorldFileError(
            e.where("samples"), f"samples must be at most {MAX_SAMPLES}, got {samples}"
        )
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


@dataclass
class RangerReading:
    """One step's data of a ranger: one value per sensor (all samples for a single sensor)."""

    ranges: np.ndarray
    intensities: np.ndarray


#: the reductions' codes (``_reduce_samples`` spells them 0, 1, 2)
_NEAREST, _MEAN, _FIRST = (REDUCTIONS.index(r) for r in REDUCTIONS)


class RangerArray(FirstHitArray):
    """All rangers of a world, sensed together: one batched ray cast per step.

    ``mounts`` gives each ranger's (robot slot or -1, pose in that robot's frame, base height).
    Samples are reduced to one reading per sensor with padded (sensor, sample) index arrays, so
    a thousand sonar rings cost the same few numpy calls as one.
    """

    ray_kind = RANGER
    #: the rays of the last cast (origins, headings, distances), kept for drawing
    last_rays: tuple | None = None

    def __init__(self, models: list[RangerModel], mounts: list[Mount]) -> None:
        self.models = models
        local, slot, z, length, sensor_of, fan_step = [], [], [], [], [], []
        self.sensors: list[Sensor] = []
        #: per ranger: (first sensor, sensor count, first ray, ray count, laser-like?)
        self.layout: list[tuple[int, int, int, int, bool]] = []
        for m, (s, pose, base_z) in zip(models, mounts, strict=True):
            first_ray = len(local)
            first_sensor = len(self.sensors)
            for sen in m.sensors:
                k = len(self.sensors)
                self.sensors.append(sen)
                sp = geometry.compose(pose, (sen.pose[0], sen.pose[1], sen.pose[3]))
                for off in ray_fan(sen.fov, sen.samples):
                    local.append((sp[0], sp[1], sp[2] + off))
                    slot.append(s)
                    z.append(base_z + sen.pose[2] + sen.size[2] / 2.0)
                    length.append(sen.range_max)
                    sensor_of.append(k)
                    fan_step.append(sen.fov / max(sen.samples - 1, 1))
            laser = len(m.sensors) == 1 and m.sensors[0].samples > 1
            self.layout.append(
                (first_sensor, len(m.sensors), first_ray, len(local) - first_ray, laser)
            )
        self.local = np.array(local, dtype=float).reshape(-1, 3)
        self.slot = np.array(slot, dtype=np.int64)
        self.z = np.array(z, dtype=float)
        self.length = np.array(length, dtype=float)
        self.sensor_of = np.array(sensor_of, dtype=np.int64)
        self.fan_step = np.array(fan_step, dtype=float)
        sens = self.sensors
        self.range_const = np.array([s.noise[0] for s in sens])[self.sensor_of]
        self.range_prop = np.array([s.noise[1] for s in sens])[self.sensor_of]
        self.angular = np.array([s.noise[2] for s in sens])[self.sensor_of]
        self.noisy = bool(np.any(self.range_const) or np.any(self.range_prop))
        self.angle_noisy = bool(np.any(self.angular))
        # padded (sensor, sample) -> ray index, -1 beyond a sensor's samples
        n_s = len(sens)
        width = max((s.samples for s in sens), default=1)
        pad = np.full((n_s, width), -1, dtype=np.int64)
        counts = np.zeros(n_s, dtype=np.int64)
        for ray, k in enumerate(sensor_of):
            pad[k, counts[k]] = ray
            counts[k] += 1
        self.pad = pad
        self.counts = counts
        self.reduce = np.array([REDUCTIONS.index(s.reduce) for s in sens], dtype=np.int8)
        # rays through each distinct lookup table
        tables: dict[bytes, tuple[np.ndarray, list[int]]] = {}
        for k, sen in enumerate(sens):
            if sen.lookup is not None:
                tables.setdefault(sen.lookup.tobytes(), (sen.lookup, []))[1].append(k)
        self.tables = [
            (tab, np.nonzero(np.isin(self.sensor_of, ks))[0]) for tab, ks in tables.values()
        ]
        self.is_lookup = np.zeros(n_s, dtype=bool)
        for _tab, rows in self.tables:
            self.is_lookup[self.sensor_of[rows]] = True
        uniform = n_s > 0 and bool(np.all(counts == counts[0])) and bool(np.all(pad >= 0))
        nearest = bool(np.all(self.reduce == _NEAREST)) and not self.is_lookup.any()
        self.simple = pad if uniform and nearest else None
        self.single = pad[:, 0].copy() if uniform and pad.shape[1] == 1 else None
        # the general reduction runs per group of sensors with the same sample count, so a
        # 180-sample laser does not pad a thousand 3-sample sonars to 180 columns
        self.groups = [
            (idx, pad[idx, :c]) for c in np.unique(counts) for idx in [np.flatnonzero(counts == c)]
        ]
        #: the compiled reduction repeats numpy's pairwise mean up to PAIRWISE_BLOCK samples
        self.compiled_reduce = not np.any((self.reduce == _MEAN) & (counts > PAIRWISE_BLOCK))
        self.ray_values = np.zeros(len(local))
        self.ray_intensity = np.zeros(len(local))
        self.values = np.zeros(n_s)
        self.intensity = np.zeros(n_s)

    def update(self, caster: Caster, poses: np.ndarray, rng: np.random.Generator) -> None:
        """Cast every ray of every ranger and reduce samples to readings."""
        if len(self.local) == 0:
            return
        ox, oy, ang = place_rays(self.local, self.slot, poses)
        ang = self.perturb(ang, rng)
        hits = caster.first_hits(Rays(ox, oy, ang, self.length, self.z, self.slot, RANGER))
        self.finish(ox, oy, ang, hits, caster, rng)

    def perturb(self, ang: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Stage's angular noise on the ray headings (before casting)."""
        if self.angle_noisy:
            return ang + self.fan_step * self.angular * rng.uniform(-1.0, 1.0, len(ang)) * 0.5
        return ang

    def finish(self, ox, oy, ang, hits: Hits, caster: Caster, rng: np.random.Generator) -> None:
        """Hits of this array's rays -> noisy ranges or raw values, reduced per sensor."""
        self.last_rays = (ox, oy, ang, hits.dist)  # kept for drawing
        d = hits.dist
        if self.noisy:
            hit = hits.seg >= 0
            u = rng.uniform(-1.0, 1.0, len(d))
            g = rng.standard_normal(len(d))
            noisy = d + d * self.range_prop * u + g * self.range_const
            d = np.where(hit, np.clip(noisy, 0.0, self.length), d)
        v = d.copy()
        for table, rows in self.tables:  # raw values through Webots-style lookup tables
            dd = d[rows]
            val = np.interp(dd, table[:, 0], table[:, 1])
            rel = np.interp(dd, table[:, 0], table[:, 2])
            v[rows] = np.maximum(val + rng.standard_normal(len(rows)) * rel * val, 0.0)
        self.ray_values = v
        if self.compiled_reduce:
            k = len(self.pad)
            out = (np.empty(len(v)), np.empty(k), np.empty(k))
            _reduce_samples(
                v, hits.seg, caster.current.ranger_return, self.pad, self.counts, self.reduce,
                self.is_lookup, self.single is not None, out,
            )  # fmt: skip
            self.ray_intensity, self.values, self.intensity = out
        else:
            self.ray_intensity, self.values, self.intensity = self.reduce_numpy(
                v, hits.seg, caster.current.ranger_return
            )

    def reduce_numpy(
        self, v: np.ndarray, seg: np.ndarray, ret: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The reduction in numpy: (ray intensities, sensor values, sensor intensities). The
        reference the compiled one (``_reduce_samples``) is tested against, and the path of a
        "mean" sensor with more than ``PAIRWISE_BLOCK`` samples."""
        inten = np.where(seg >= 0, ret[np.maximum(seg, 0)], 0.0)
        if self.single is not None:  # one sample per sensor: every reduction is the sample
            return inten, v[self.single], inten[self.single]
        if self.simple is not None:  # every sensor: same samples, no table, nearest
            j = np.argmin(v[self.simple], axis=1)
            pick = self.simple[np.arange(len(j)), j]
            return inten, v[pick], inten[pick]
        values, intensity = np.empty(len(self.pad)), np.empty(len(self.pad))
        for idx, pad in self.groups:
            pv, pi = v[pad], inten[pad]
            key = np.where(self.is_lookup[idx, None], -pv, pv)  # nearest: least range, most raw
            j = np.argmin(key, axis=1)
            rows = np.arange(len(pad))
            near_v, near_i = pv[rows, j], pi[rows, j]
            mean_v = np.nansum(pv, axis=1) / self.counts[idx]
            mean_i = pi.sum(axis=1) / self.counts[idx]
            red = self.reduce[idx]
            values[idx] = np.select([red == _NEAREST, red == _MEAN], [near_v, mean_v], pv[:, 0])
            intensity[idx] = np.select([red == _NEAREST, red == _MEAN], [near_i, mean_i], pi[:, 0])
        return inten, values, intensity

    def reading(self, k: int) -> RangerReading:
        """Ranger ``k``'s current data (copies, safe to keep)."""
        s0, ns, r0, nr, laser = self.layout[k]
        if laser:
            return RangerReading(
                self.ray_values[r0 : r0 + nr].copy(), self.ray_intensity[r0 : r0 + nr].copy()
            )
        return RangerReading(self.values[s0 : s0 + ns].copy(), self.intensity[s0 : s0 + ns].copy())
