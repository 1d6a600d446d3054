"""defaults.toml: one file of named constants, each marked [paper] or [chosen]; --params files."""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path

import pytest
from zenstage.client.stl import params

#: The paper's values, which the defaults must carry unchanged.
PAPER = {
    "fitness.rho": 8.0,
    "epuck.obstacle_ir": 250.0,
    "epuck.collision_ir": 2400.0,
    "pioneer.psi_rad": 0.00683,
    "pioneer.wheel_radius_m": 0.095,
    "pioneer.epuck_wheel_radius_m": 0.0205,
    "pioneer.epuck_axle_m": 0.052,
    "pioneer.zeta": 1.575,
    "ltl.rho": 1.0,
}


def test_every_default_is_marked_paper_or_chosen():
    section = ""
    keys = []
    for line in params.DEFAULTS_PATH.read_text().splitlines():
        m = re.match(r"\[(\w+)\]", line)
        if m:
            section = m.group(1)
            continue
        m = re.match(r"(\w+)\s*=", line)
        if m:
            name = f"{section}.{m.group(1)}"
            keys.append(name)
            tag = "[paper]" if name in PAPER else "[chosen]"
            assert tag in line, f"{name} should be marked {tag}: {line!r}"
    p = params.load()
    fields = [
        f"{s.name}.{f.name}"
        for s in dataclasses.fields(p)
        for f in dataclasses.fields(getattr(p, s.name))
    ]
    assert sorted(keys) == sorted(fields)


def test_the_papers_sonar_thresholds_are_the_calibrations_paper_reading():
    # tau1 and tau2 are calibrated now ([chosen]); the paper's 0.15 and 0.04 m stay its start
    from zenstage.tools.experiment.candidates import PAPER as READING

    assert (READING["pioneer"]["obstacle_m"], READING["pioneer"]["collision_m"]) == (0.15, 0.04)
    assert params.load().pioneer.collision_m < params.load().pioneer.obstacle_m


def test_paper_values():
    p = params.load()
    for name, value in PAPER.items():
        section, key = name.split(".")
        assert getattr(getattr(p, section), key) == value, name


def _write(tmp_path: Path, text: str) -> Path:
    f = tmp_path / "p.toml"
    f.write_text(text)
    return f


def test_override_some_values(tmp_path: Path):
    p = params.load(_write(tmp_path, "[idiotypic]\nk1 = 0.2\n[fitness]\nrho = 1\n"))
    assert p.idiotypic.k1 == 0.2
    assert p.fitness.rho == 1.0 and isinstance(p.fitness.rho, float)
    assert p.idiotypic.k2 == params.load().idiotypic.k2


@pytest.mark.parametrize(
    ("text", "line", "expected"),
    [
        ("[idiotypic]\nk1 = 0.2\nk9 = 1\n", 3, 'unknown parameter "idiotypic.k9"'),
        ("# x\n[network]\nk1 = 1\n", 2, 'unknown section "[network]"'),
        ("[idiotypic]\n\nk1 = 'big'\n", 3, "idiotypic.k1 must be a number, got 'big'"),
        ("[weblobs]\nhue_min = 1.5\n", 2, "weblobs.hue_min must be an integer, got 1.5"),
        ("[fitness]\nrho = -1\n", 2, "fitness.rho must be a number >= 0, got -1"),
        ("[idiotypic]\nb = true\n", 2, "idiotypic.b must be a number, got True"),
        ("[pioneer]\ncollision_m = 0.2\n", 2, "collision_m (tau2) must be below obstacle_m"),
        ("[fitness]\nrho = = 3\n", 2, "not valid TOML"),
    ],
)
def test_bad_file_names_file_line_and_key(tmp_path: Path, text: str, line: int, expected: str):
    f = _write(tmp_path, text)
    with pytest.raises(params.ParamsError) as e:
        params.load(f)
    msg = str(e.value)
    assert msg.startswith(f"{f}:{line}: "), msg
    assert expected in msg
    assert "\n" not in msg


def test_missing_file(tmp_path: Path):
    with pytest.raises(params.ParamsError, match="cannot read"):
        params.load(tmp_path / "none.toml")
