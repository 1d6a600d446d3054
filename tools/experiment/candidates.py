"""The calibration's steps and their candidates (``zenstage calibrate``, ``calibrate.py``).

Each step turns a few Pioneer-side knobs; each candidate is the values it tries, written over
what the steps before chose, starting from the paper's reading of every knob (``PAPER``).
"""

from __future__ import annotations

import json
from dataclasses import dataclass

from ...client.stl.network import IDIOTYPIC, RL

#: The modes a step runs unless it says otherwise: the paper's two.
MODES = (IDIOTYPIC, RL)


@dataclass(frozen=True)
class Candidate:
    name: str
    values: dict  # section -> key -> value, written over what earlier steps chose


@dataclass(frozen=True)
class Step:
    name: str
    question: str
    candidates: tuple[Candidate, ...]
    #: the modes the step's knobs act on (and its runs use)
    modes: tuple[str, ...] = MODES


def _similar(tau: float) -> Candidate:
    return Candidate(
        f"similar-tau{tau:g}", {"pioneer": {"kinematics": "similar", "similarity_tau": tau}}
    )


#: The paper's reading of every knob the steps turn (the start of the first step).
PAPER = {
    "pioneer": {
        "hull_relative": False,
        "stall_is_collision": False,
        "sonar_sides": "paper",
        "obstacle_m": 0.15,
        "collision_m": 0.04,
        "kinematics": "paper",
    },
    "selection": {"min_score": 0.0, "keep_current": False},
    "reinforcement": {"restore": 0.0, "target_unfound": 0.0},
    "genome": {"unfinished_weight": 0.0},
}
#: tau1 and tau2 of the e-puck (IR 250 and 2400: 2.90 and 0.43 cm from the sensor by Webots'
#: table, 2.56 and 0.09 cm from the hull, the sensors sitting 3.4 mm inside it) times k = 6.3.
SCALED_THRESHOLDS = {"obstacle_m": 0.16, "collision_m": 0.006}

#: The sensing step's candidates: (hull_relative, stall_is_collision, sonar_sides).
SENSING_KEYS = ("hull_relative", "stall_is_collision", "sonar_sides")
SENSING = {
    "paper": (False, False, "paper"),
    "hull": (True, False, "paper"),
    "hull+stall": (True, True, "paper"),
    "axle": (False, False, "axle"),
    "axle+hull+stall": (True, True, "axle"),
}
#: A set is competent when it reaches the e-puck's goal alone in at least this share of its
#: runs (the issue's "most seeded runs"); each competent set is then run alone on the Pioneer.
COMPETENT_SHARE = 0.5

STEPS = (
    Step(
        "fitness",
        "eq. (1)'s t for a set that never reached the goal in the LTL phase: its time limit "
        "(the paper's t), or t e^w, the LTL's cost of a time-out that covered none of the route",
        tuple(
            Candidate(name, {"genome": {"unfinished_weight": w}})
            for name, w in (("paper", 0.0), ("w=1.5", 1.5), ("w=3", 3.0))
        ),
    ),
    Step(
        "sensing",
        "what the sonars read (blocks 4 and 7): raw ranges or ranges from the hull, a stall "
        "read as a collision, and each sonar's side by the paper's grouping or by the axle",
        tuple(
            Candidate(name, {"pioneer": dict(zip(SENSING_KEYS, values, strict=True))})
            for name, values in SENSING.items()
        ),
    ),
    Step(
        "thresholds",
        "tau1 and tau2: the paper's 0.15 and 0.04 m, or the e-puck's scaled by k = 6.3",
        (
            Candidate("paper", {"pioneer": {"obstacle_m": 0.15, "collision_m": 0.04}}),
            Candidate("scaled", {"pioneer": SCALED_THRESHOLDS}),
        ),
    ),
    Step(
        "selection",
        "whether an antibody that scores about 0 for the antigen may run, ties keep the "
        "running antibody, and an exhausted antigen's scores are restored",
        (
            Candidate(
                "spec",
                {
                    "selection": {"min_score": 0.0, "keep_current": False},
                    "reinforcement": {"restore": 0.0},
                },
            ),
            Candidate(
                "gated",
                {
                    "selection": {"min_score": 1.0, "keep_current": True},
                    "reinforcement": {"restore": 0.5},
                },
            ),
        ),
    ),
    Step(
        "search",
        "a reward per cycle the target stays unseen ([reinforcement] target_unfound): the "
        "spec's 0 rewards a search only when the target appears, so a search that circles in "
        "the open is never marked down (issue 23); a cost lets the network move on to another "
        "set's search",
        tuple(
            Candidate(f"unfound={v:g}", {"reinforcement": {"target_unfound": v}})
            for v in (0.0, -0.5, -2.0, -8.0)
        ),
    ),
    Step(
        "kinematics",
        "the paper's eq. (2)/(3), or the e-puck scaled by k = 6.3 and slowed by tau",
        (
            Candidate("paper", {"pioneer": {"kinematics": "paper"}}),
            _similar(1.5),
            _similar(2.0),
            _similar(3.0),
            _similar(4.0),
        ),
    ),
    Step(
        "network",
        "the idiotypic constants k1 (stimulation) and b (concentration growth), which were "
        "chosen on the e-puck; idiotypic runs only",
        tuple(
            Candidate(f"k1={k1:g},b={b:g}", {"idiotypic": {"k1": k1, "b": b}})
            for k1 in (0.01, 0.05, 0.2)
            for b in (0.0005, 0.002, 0.008)
        ),
        modes=(IDIOTYPIC,),
    ),
)


def merged(base: dict, over: dict) -> dict:
    out = {s: dict(v) for s, v in base.items()}
    for s, v in over.items():
        out.setdefault(s, {}).update(v)
    return out


def _toml_value(v: bool | int | float | str) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return json.dumps(v)
    return repr(v)


def toml_text(values: dict) -> str:
    """A parameter file holding ``values`` (sections of keys)."""
    lines = []
    for section in sorted(values):
        lines.append(f"[{section}]")
        lines += [f"{k} = {_toml_value(values[section][k])}" for k in sorted(values[section])]
        lines.append("")
    return "\n".join(lines)
