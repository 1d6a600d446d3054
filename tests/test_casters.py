"""One caster contract: both casters meet ``casters.Caster`` and nothing asks which one it has.

``tests/test_fastcast.py`` checks the compiled caster against the reference ray for ray; here
the reference itself is checked on a scene small enough to work out by hand.
"""

from __future__ import annotations

import inspect
import re

import numpy as np
import pytest
from conftest import ROOT
from numba import njit
from zenstage.server.casters import Caster, kernels
from zenstage.server.casters.fastcast import CompiledCaster
from zenstage.server.casters.raycast import RayCaster
from zenstage.server.casters.rays import BLOB, CAMERA, RANGER, RAY_KINDS, Rays, Segments

CASTERS = [RayCaster, CompiledCaster]


def _segments(edges, slot, visible=None, zmax=0.5) -> Segments:
    n = len(edges)
    vis = np.ones((RAY_KINDS, n), dtype=bool) if visible is None else visible
    return Segments(
        np.asarray(edges, dtype=float), np.zeros(n, dtype=np.int64),
        np.full(n, slot, dtype=np.int64), vis, np.ones(n), np.tile([0.5, 0.5, 0.5, 1.0], (n, 1)),
        np.zeros(n), np.full(n, zmax),
    )  # fmt: skip


def _scene(cls):
    """A wall at x = 2 (rangers see it, blobfinders do not; 0.5 m high) and one robot, a 0.4-m
    square, its template in its own frame."""
    vis = np.ones((RAY_KINDS, 1), dtype=bool)
    vis[BLOB] = False
    wall = _segments([[2.0, -1.0, 2.0, 1.0]], -1, vis)
    sq = np.array([[-0.2, -0.2], [0.2, -0.2], [0.2, 0.2], [-0.2, 0.2]])
    body = _segments(np.hstack([sq, np.roll(sq, -1, axis=0)]), 0)
    return cls(wall, body, 1)


@pytest.mark.parametrize("cls", CASTERS, ids=lambda c: c.__name__)
def test_both_casters_meet_the_contract(cls):
    caster = _scene(cls)
    assert isinstance(caster, Caster)
    for name, member in vars(Caster).items():
        if callable(member) and not name.startswith("_"):
            want = list(inspect.signature(member).parameters)
            assert list(inspect.signature(getattr(cls, name)).parameters) == want, name
    assert isinstance(caster.skips_unseen_bodies, bool)


@pytest.mark.parametrize("cls", CASTERS, ids=lambda c: c.__name__)
def test_rays_meet_what_their_kind_height_and_owner_allow(cls):
    caster = _scene(cls)
    caster.update(np.array([[-1.0, 0.0, 0.0]]))  # the robot's body now spans x -1.2 .. -0.8
    n = 5
    rays = Rays(
        np.array([-1.0, -3.0, 0.0, 0.0, 0.0]),  # from the robot; from beyond it; three at 0
        np.zeros(n),
        np.zeros(n),  # all heading +x
        np.full(n, 5.0),
        np.array([0.1, 0.1, 0.1, 0.9, 0.9]),  # the last two above the wall
        np.array([0, -1, -1, -1, -1]),
        np.array([RANGER, RANGER, BLOB, RANGER, CAMERA]),
    )
    h = caster.first_hits(rays)
    # its own body is invisible to the robot's ray; from x=-3 the body's near side at -1.2;
    # a blobfinder does not see the wall; a ranger above it misses; a camera sees any height
    assert np.allclose(h.dist, [3.0, 1.8, 5.0, 5.0, 2.0])
    assert list(h.seg) == [0, 4, -1, -1, 0]
    ri, si, t = caster.all_hits(rays)
    assert list(ri) == [0, 1, 1, 1, 4] and list(si) == [0, 4, 2, 0, 0]
    assert np.allclose(t, [3.0, 1.8, 2.2, 5.0, 2.0])


def test_no_module_asks_which_caster_it_has():
    """Callers use the contract alone: no ``getattr``/``hasattr``/``isinstance``/``type`` on a
    caster, no ``caster.compiled`` flag."""
    probe = re.compile(
        r"(getattr|hasattr|isinstance|type)\(\s*[\w.]*caster\b|caster\.compiled|compiled\s*=\s*True",
        re.IGNORECASE,
    )
    found = []
    for folder in ("server", "client", "tools", "proxies"):
        for path in sorted((ROOT / folder).rglob("*.py")):
            for k, line in enumerate(path.read_text().splitlines(), 1):
                if probe.search(line):
                    found.append(f"{path.relative_to(ROOT)}:{k}: {line.strip()}")
    assert not found, "\n".join(found)


def test_numba_still_compiles_a_kernel_without_reference_counts():
    """``kernels.NO_REFCOUNTS`` is numba's private ``_nrt`` option: the casts' inner loops are
    compiled with it (half their time was reference counting). This fails if numba drops it."""

    def total(pair, n):
        s = 0.0
        for i in range(n):
            a, b = pair
            s += a[i] + b[i]
        return s

    counted, plain = njit(total), njit(**kernels.NO_REFCOUNTS)(total)
    args = ((np.ones(3), np.ones(3)), 3)
    assert counted(*args) == plain(*args) == 6.0

    def ir(f):
        return "".join(f.inspect_llvm().values())

    assert "NRT_decref" in ir(counted) and "NRT_decref" not in ir(plain)
    for kernel in (kernels._first_hits, kernels._every_hit):
        assert kernel.targetoptions["_nrt"] is False
