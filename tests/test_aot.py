"""The kernels compiled ahead of time (``server/casters/aot.py``, ``zenstage compile``): the same
bits as numba's, their first call checked, and never loaded for other sources.

The reference digests (``test_reference.py``) run on them too whenever they are built (the
suite's setup builds them); here one process with them and one without run the same worlds and
must agree on every state and reading, with no call of the wrong types and numba never loaded.
"""

from __future__ import annotations

import importlib.machinery
import json
import os
import subprocess
import sys

import numpy as np
import pytest
from conftest import STAGE_WORLDS, WORLDS, run_cli
from zenstage.server.casters import aot, jit

#: worlds each process steps: the e-puck's (IR lookup), the Pioneer's (sonar, blobfinder,
#: camera), two robots meeting, Stage's own (laser and sonar)
RUN_WORLDS = [WORLDS / "training.world", WORLDS / "s1.world", WORLDS / "duo.world",
              STAGE_WORLDS / "simple.world"]  # fmt: skip

RUN = """
import hashlib, json, sys
import numpy as np
from zenstage.server.sim import world as world_mod
from zenstage.server.casters import aot
out = {}
for path in sys.argv[1:]:
    w = world_mod.load(path, seed=3)
    w.quit_time = 0.0
    for i, name in enumerate(w.robots):
        w.set_speed(name, 0.25 + 0.05 * i, 0.0, 0.6 - 0.3 * i)
    h = hashlib.sha256()
    for _ in range(60):
        w.step()
        h.update(w.poses.tobytes())
        h.update(w.drive.stall.tobytes())
        for m in w.rangers:
            r = w.reading(m)
            h.update(r.ranges.tobytes())
            h.update(np.asarray(r.intensities).tobytes())
        for m in w.blobfinders:
            h.update(repr(w.reading(m)).encode())
    for m in w.cameras:
        h.update(w.image(m).tobytes())
    out[path] = h.hexdigest()
print(json.dumps({"digests": out, "numba": "numba" in sys.modules,
                  "aot": aot.module_loaded(), "mismatches": aot.MISMATCHES}))
"""


def _run(aot_on: bool) -> dict:
    worlds = [str(p) for p in RUN_WORLDS if p.exists()]
    env = {**os.environ, "ZENSTAGE_AOT": "1" if aot_on else "0", "ZENSTAGE_AOT_CHECK": "1"}
    r = subprocess.run([sys.executable, "-c", RUN, *worlds], capture_output=True, text=True,
                       timeout=300, env=env)  # fmt: skip
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout.splitlines()[-1])


def test_the_kernels_compiled_ahead_give_numbas_bits_without_numba():
    assert aot.find() is not None, "no kernels compiled for these sources: run zenstage compile"
    ahead, jitted = _run(True), _run(False)
    assert ahead["aot"] and not ahead["numba"], "numba loaded beside the compiled kernels"
    assert ahead["mismatches"] == []
    assert jitted["numba"] and not jitted["aot"]
    assert ahead["digests"] == jitted["digests"]


def test_a_call_of_other_types_goes_to_numba(monkeypatch):
    """The first call is checked: int arrays where floats were compiled for run numba's
    kernel (pycc's would read the ints as floats), and the mismatch is counted."""
    if aot.find() is None:
        pytest.skip("no kernels compiled ahead of time")
    from zenstage.server.casters import trig

    kernel = jit.Kernel(trig._atan.py_func, trig._atan.options)
    kernel.qualname = trig._atan.qualname  # the module's _atan: float64 1-D, C
    monkeypatch.setattr(aot, "MISMATCHES", [])
    ints = np.arange(4, dtype=np.int64)
    assert np.array_equal(kernel(ints), np.arctan(ints.astype(float)))
    assert [kernel.qualname] == aot.MISMATCHES
    assert kernel._compiled is kernel._dispatcher  # numba's from now on


def test_a_module_built_for_other_sources_is_not_loaded(monkeypatch, tmp_path):
    found = aot.find()
    if found is None:
        pytest.skip("no kernels compiled ahead of time")
    so, meta = found
    monkeypatch.setenv("ZENSTAGE_KERNELS", str(tmp_path))
    (tmp_path / so.name).symlink_to(so)
    (tmp_path / meta.name).symlink_to(meta)
    assert aot.find() == (tmp_path / so.name, tmp_path / meta.name)
    monkeypatch.setattr(aot, "SOURCE_DIRS", (*aot.SOURCE_DIRS, WORLDS))  # other sources
    assert aot.find() is None


@pytest.mark.parametrize(
    ("value", "spec", "ok"),
    [
        (np.zeros(3), ["array", "float64", 1, "C"], True),
        (np.zeros(3, np.int64), ["array", "float64", 1, "C"], False),
        (np.zeros((2, 3)), ["array", "float64", 1, "C"], False),
        (np.zeros((3, 3))[:, 0], ["array", "float64", 1, "C"], False),
        (np.zeros((3, 3))[:, 0], ["array", "float64", 1, "A"], True),
        (np.zeros((3, 2), order="F"), ["array", "float64", 2, "F"], True),
        ((np.zeros(2), 1), ["tuple", [["array", "float64", 1, "C"], ["int"]]], True),
        ((np.zeros(2),), ["tuple", [["array", "float64", 1, "C"], ["int"]]], False),
        (2, ["float"], True),
        (2.5, ["int"], False),
        (np.int64(2), ["int"], True),
        (True, ["bool"], True),
        ([1.0], ["array", "float64", 1, "C"], False),
    ],
)
def test_matches_reads_what_pycc_would_not(value, spec, ok):
    assert aot.matches(value, spec) is ok


def test_every_kernel_is_declared_through_jit():
    """A kernel decorated with numba's own ``njit`` would load numba at import: every
    ``@njit`` of the simulation is ``casters/jit.py``'s."""
    import zenstage.server.casters.kernels  # noqa: F401
    import zenstage.server.sim.contact  # noqa: F401

    names = {k.qualname for k in jit.KERNELS}
    for must in ("zenstage.server.casters.kernels.place_and_cast",
                 "zenstage.server.sim.contact.resolve",
                 "zenstage.server.casters.binning.bin_segments"):  # fmt: skip
        assert must in names


def test_compile_says_whether_the_kernels_are_current_and_where():
    found = aot.find()
    r = run_cli("compile", "--check")
    if found is None:
        assert r.returncode == 1 and "not compiled for these sources" in r.stdout
        return
    assert r.returncode == 0 and str(found[0]) in r.stdout
    r = run_cli("compile")  # nothing changed: nothing compiled
    assert r.returncode == 0 and r.stdout.startswith("kernels: up to date")


def test_compile_into_a_folder_it_cannot_write_is_one_line():
    r = run_cli("compile", "-o", "/proc/zenstage-kernels")
    assert r.returncode == 2
    assert r.stderr.strip() == (
        "zenstage compile: no writable directory for the kernels: /proc/zenstage-kernels"
    )


def test_a_module_that_will_not_load_leaves_the_kernels_to_numba(monkeypatch, tmp_path):
    """A broken file under the right name (a build cut short, a disk error) is no error for a
    world: numba compiles the kernels, and ``compile --check`` says why."""
    name = aot.module_name(aot.source_key())
    suffix = importlib.machinery.EXTENSION_SUFFIXES[0]
    (tmp_path / (name + suffix)).write_bytes(b"not a shared object")
    (tmp_path / (name + ".json")).write_text('{"kernels": {}}')
    code = (
        "from zenstage.server.casters import aot\n"
        "from zenstage.server.sim import world\n"
        f"w = world.load({str(WORLDS / 's1.world')!r}); w.step()\n"
        "print(aot.module_loaded(), aot.load_error() is not None)"
    )
    env = {**os.environ, "ZENSTAGE_KERNELS": str(tmp_path)}
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       timeout=300, env=env)  # fmt: skip
    assert r.returncode == 0, r.stderr
    assert r.stdout.split() == ["False", "True"]
    monkeypatch.setenv("ZENSTAGE_KERNELS", str(tmp_path))
    r = run_cli("compile", "--check")
    assert r.returncode == 1 and "numba compiles them" in r.stdout
