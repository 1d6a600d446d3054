"""Refactors change nothing: today's simulation against digests made before them.

``tests/data/reference/sim.json`` was made by ``make.py`` beside it on the code before the kind
registry, scene and sensing (issue 12), with the numpy ray caster; the compiled caster must
give the same (states bit for bit, readings as the wire carries them).
"""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent / "data" / "reference"


def _make():
    spec = importlib.util.spec_from_file_location("reference_make", HERE / "make.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


#: the numpy caster's run is the slower: the fast tier checks the compiled caster's alone
@pytest.mark.parametrize("caster", ["compiled", pytest.param("numpy", marks=pytest.mark.slow)])
def test_the_simulation_is_what_it_was(caster, monkeypatch):
    monkeypatch.setenv("ZENSTAGE_CASTER", caster)
    want = json.loads((HERE / "sim.json").read_text())
    got = _make().digests()
    assert got.keys() == want.keys()
    for world in want:
        assert got[world] == want[world], f"{world} ({caster} caster) differs from the reference"
