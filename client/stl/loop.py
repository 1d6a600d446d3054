"""The STL main loop: the transfer paper's 11 blocks (its sec. 3.5), shared by every robot.

This module imports no platform module. It drives any object with the paper's module methods
(:class:`Robot`: ``InitializeRobot``, ``ReadSensors``, ``GetBlobInfo``, ``Execute``, plus the
sensor comparison block 7 needs and the episode's result); ``client/platforms/epuck.py`` and
``pioneer.py`` are the two there are. ::

    1   Initialize robot                    robot.InitializeRobot()
    2   Read genetic sequence *             genome.read()
    3   Build matrices P and I *            Network(...)
        REPEAT
    4       Read sensors                    robot.ReadSensors()
    5       Read camera                     robot.GetBlobInfo()
    6       Determine antigen code *        antigens.antigen()
    7       Score previous behaviour        reinforcement.reward() (+ robot.ObstacleChange())
    8       Update P *                      Network.reinforce()
    9       Select behaviour *              Network.match(), .choose() / .select_rl()
                                            (baselines: .fittest / .select_random())
    10      Update antibody concentrations *  Network.update_concentrations()
    11      Execute behaviour               behaviours.wheel_speeds() -> robot.Execute(L, R)
        UNTIL the episode ends (goal or time out) or max_cycles
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple, Protocol, TextIO

import numpy as np

from . import antigens, behaviours, reinforcement
from . import genome as genome_mod
from .antigens import OBSTACLE_RIGHT
from .genome import Behaviour
from .network import IDIOTYPIC, MODES, RANDOM, SINGLE, Network
from .params import Params
from .sensing import BlobInfo, Sensors

#: A hook after block 8: (network, antibody i, antigen j, reward, the robot's generator).
Learner = Callable[[Network, int, int, float, np.random.Generator], None]


class Cycle(NamedTuple):
    """One executed control cycle, as a ``trace`` sees it (blocks 4-11's results)."""

    sensors: Sensors
    blob: BlobInfo
    antigen: int  # j, file code 0..7
    antibody: int  # i, the behaviour set that ran
    behaviour: Behaviour  # what set i does for antigen j (its T says the type)
    wheels: tuple[float, float]  # (L, R) psi/s as executed
    reward: float  # block 7's reward for the previous cycle's behaviour
    match: float  # set i's reinforcement score for antigen j when it was chosen (0..100)
    net: Network  # the network after this cycle's choice (P, concentrations c), not a copy


class Robot(Protocol):
    """What the loop needs of a platform module (the paper's sec. 3.5 methods)."""

    platform: str
    robot: str

    def InitializeRobot(self) -> None: ...
    def ReadSensors(self) -> Sensors: ...
    def GetBlobInfo(self) -> BlobInfo: ...
    def ObstacleChange(self, prev: Sensors, now: Sensors) -> int: ...
    def Execute(self, left: float, right: float) -> None: ...
    def Episode(self) -> dict: ...


@dataclass
class Outcome:
    """How a run ended, for the command line and the tools."""

    status: str  # "goal", "timeout" (the world's quit_time) or "stopped" (max_cycles)
    task_time: float  # s of sim time
    collisions: int
    cycles: int
    switches: int  # cycles whose executed antibody differs from the previous cycle's
    mode: str
    platform: str
    robot: str
    seed: int
    controller_cpu_s: float = 0.0  # thread CPU time from each Read's return to the cycle's end
    antibody_use: list[int] = field(default_factory=list)  # cycles each antibody ran
    #: the network as the run left it (final scores, behaviours after any replacement)
    network: Network | None = field(default=None, repr=False, compare=False)

    def line(self) -> str:
        """The one line ``zenstage run stl`` prints."""
        return (
            f"stl: {self.status} at {self.task_time:.1f} s, {self.collisions} collisions "
            f"({self.platform} {self.robot}, {self.mode}, seed {self.seed}, {self.cycles} "
            f"cycles, {self.switches} antibody changes)"
        )

    def as_dict(self) -> dict:
        """The outcome's figures (without the network), for JSON."""
        return {k: v for k, v in self.__dict__.items() if k != "network"}


class PoseTrail:
    """A ``trace`` for :func:`run` that keeps every ``every``-th cycle's pose (x m, y m, yaw rad),
    rounded to ``digits``: the robot's path for trail pictures and result files."""

    def __init__(self, every: int = 1, digits: int = 5) -> None:
        self.every, self.digits = every, digits
        self.poses: list[list[float]] = []
        self.n = 0

    def __call__(self, cycle: Cycle) -> None:
        if self.n % self.every == 0:
            self.poses.append([round(v, self.digits) for v in cycle.sensors.pose])
        self.n += 1


def _log_line(
    cycle: int,
    sensors: Sensors,
    j: int,
    i: int,
    wheels: tuple[float, float],
    reward: float,
    net: Network,
) -> str:
    """One cycle of ``--log``: time, pose, antigen, antibody, wheel speeds, P row, conc."""
    return (
        json.dumps(
            {
                "cycle": cycle,
                "t": round(sensors.time, 6),
                "pose": [round(v, 5) for v in sensors.pose],
                "antigen": j,
                "antibody": i,
                "wheels": [round(w, 4) for w in wheels],
                "reward": reward,
                "P": [round(v, 5) for v in net.P[i]],
                "c": [round(v, 5) for v in net.c],
            }
        )
        + "\n"
    )


def run(
    robot: Robot,
    genome: str | Path | genome_mod.Genome,
    params: Params,
    mode: str = IDIOTYPIC,
    seed: int = 0,
    log: TextIO | None = None,
    max_cycles: int = 0,
    after_reinforce: Learner | None = None,
    trace: Callable[[Cycle], None] | None = None,
    time_cpu: bool = False,
) -> Outcome:
    """Run the 11 blocks until the episode ends (or ``max_cycles`` > 0 cycles have run).

    ``after_reinforce(net, i, j, reward, rng)``, if given, runs after each block 8 with the
    antibody i and antigen j just scored: the LTL phase replaces poor behaviours there.
    ``trace(cycle)``, if given, sees each executed :class:`Cycle` (poses for trails,
    diagnostics; without the JSON of ``log``). ``mode`` picks block 9's rule (``network.MODES``:
    the idiotypic network, RL only, or the baselines ``single`` and ``random``; only the
    idiotypic network runs block 10). ``time_cpu`` measures the controller's own thread CPU
    time per cycle (``Outcome.controller_cpu_s``, 0 without it), at the cost of two clock
    reads a cycle.
    """
    if mode not in MODES:
        raise ValueError(f"mode must be one of {', '.join(MODES)}, got {mode!r}")
    rng = np.random.default_rng(seed)  # the robot's one generator: every random choice
    robot.InitializeRobot()  # 1
    if not isinstance(genome, genome_mod.Genome):
        genome = genome_mod.read(genome, params)  # 2
    net = Network(genome, params)  # 3
    growth = params.target.growth
    table = params.reinforcement
    reward = reinforcement.reward
    wheel_speeds = behaviours.wheel_speeds
    antigen = antigens.antigen
    clock = time.thread_time
    idiotypic, single, randomly = mode == IDIOTYPIC, mode == SINGLE, mode == RANDOM
    # what one cycle leaves for the next one's block 7: sensors, blob, antigen, antibody, wheels
    prev: tuple[Sensors, BlobInfo, int, int, tuple[float, float]] | None = None
    cycles = switches = 0
    use = [0] * net.n
    cpu = 0.0
    timed = time_cpu and hasattr(robot, "read_done_at")
    if timed:
        robot.time_reads = True
    while True:
        sensors = robot.ReadSensors()  # 4
        if time_cpu:
            t0 = robot.read_done_at if timed else clock()
        if sensors.done or (max_cycles and cycles >= max_cycles):
            break
        blob = robot.GetBlobInfo()  # 5
        j = antigen(sensors.proximity, blob.seen)  # 6
        r = 0.0
        if prev is not None:
            p_sensors, p_blob, p_j, p_i, p_wheels = prev
            r = reward(  # 7
                p_j,
                j,
                p_blob,
                blob,
                robot.ObstacleChange(p_sensors, sensors) if p_j >= OBSTACLE_RIGHT else 0,
                sensors.stalled,
                p_wheels != (0.0, 0.0),
                table,
                growth,
            )
            net.reinforce(p_i, p_j, r)  # 8
            if after_reinforce is not None:
                after_reinforce(net, p_i, p_j, r, rng)
        current = prev[3] if prev is not None else -1
        if idiotypic:
            adjusted = net.match(j, rng).adjusted  # 9: S' from S, the winner's idiotope, c
            net.update_concentrations(adjusted)  # 10
            i = net.choose(adjusted, j, rng, current)  # (9, the spec's step 5: argmax S' c)
        elif single:
            i = net.fittest  # 9: the fittest set, never another
        elif randomly:
            i = net.select_random(j, rng)  # 9: a uniformly random eligible set
        else:
            i = net.select_rl(j, rng, current)  # 9: argmax P
        if prev is not None and i != prev[3]:
            switches += 1
        b = net.behaviours[i][j]
        wheels = wheel_speeds(b, rng, blob.side)  # 11
        robot.Execute(*wheels)
        use[i] += 1
        if log is not None:
            log.write(_log_line(cycles, sensors, j, i, wheels, r, net))
        if trace is not None:
            trace(Cycle(sensors, blob, j, i, b, wheels, r, net.scores[i][j], net))
        prev = (sensors, blob, j, i, wheels)
        cycles += 1
        if time_cpu:
            cpu += clock() - t0
    ep = robot.Episode()
    status = ep.get("status", "running")
    return Outcome(
        status="stopped" if status == "running" else status,
        task_time=float(ep.get("time") if ep.get("time") is not None else sensors.time),
        collisions=int(ep.get("collisions", 0)),
        cycles=cycles,
        switches=switches,
        mode=mode,
        platform=robot.platform,
        robot=robot.robot,
        seed=seed,
        controller_cpu_s=max(cpu, 0.0),
        antibody_use=use,
        network=net,
    )
