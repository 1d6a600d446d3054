"""The private names of other libraries zenstage uses, each behind one small function: these
fail loudly when a numpy, pymunk, numba or Python changes them (zenstage itself would quietly
take the slower public path, or a later exit hook).

- ``numpy._core.umath.clip`` (``models/position.py`` ``clip_ufunc``): np.clip without its
  wrapper, the same values;
- ``pymunk._chipmunk.lib``, ``Space._space``, ``Body._body`` (``physics.py`` ``chipmunk``):
  a body placed by Chipmunk's own calls, as pymunk's setters place it;
- ``threading._register_atexit`` (``zenoh_transport.py`` ``before_threads_join``): a hook
  that runs before Python joins its threads;
- numba's probes for BLAS and cffi (``casters/jit.py`` ``HIDDEN``): numba loaded without
  scipy.linalg and cffi, which no kernel uses.
"""

from __future__ import annotations

import subprocess
import sys
import threading

import numpy as np
import pymunk
from zenstage.server.sim import physics
from zenstage.server.sim.models import position


def test_numpy_has_its_clip_ufunc_and_it_clips_as_np_clip():
    from numpy._core.umath import clip

    assert position.clip_ufunc() is clip and position._clip is clip
    rng = np.random.default_rng(3)
    v = rng.normal(size=(50, 3)) * 2.0
    v[0] = (np.nan, -0.0, 0.0)
    v[1] = (np.inf, -np.inf, 1.0)
    lo, hi = np.array([-1.0, 0.0, -0.5]), np.array([1.0, 0.0, 0.5])
    want = np.clip(v, lo, hi)
    got = v.copy()
    clip(got, lo, hi, out=got)
    assert got.tobytes() == want.tobytes()  # the same bits, -0.0 and NaN included


def _one_robot(cp_off: bool) -> physics.Physics:
    wall = physics.StaticPart(0, np.array([[1.0, -1.0, 1.0, 1.0]]), 0.0, 1.0)
    square = np.array([[-0.1, -0.1], [0.1, -0.1], [0.1, 0.1], [-0.1, 0.1]])
    body = physics.MoverPart(1, [square], np.zeros((0, 4)), 0.0, 1.0)
    p = physics.Physics([wall], [[body]], [True], np.array([0.2]), 0.02, narrow="pymunk")
    p.attach()
    if cp_off:
        p.oracle()._cp = None  # pymunk's public setters
    return p


def test_pymunk_lets_us_at_chipmunk_and_it_places_bodies_as_the_setters_do():
    from pymunk._chipmunk import lib

    space, body = pymunk.Space(), pymunk.Body(body_type=pymunk.Body.KINEMATIC)
    cp, sp, (bp,) = physics.chipmunk(space, [body])
    assert cp is lib and sp is space._space and bp is body._body
    for name in ("cpBodySetPosition", "cpBodySetAngle", "cpSpaceReindexShapesForBody"):
        assert callable(getattr(lib, name)), name
    fast, public = _one_robot(False), _one_robot(True)
    assert fast.oracle()._cp is lib
    for p in (fast, public):
        p.place(0, 0.3, -0.2, 0.7)
    (o0, b0), (o1, b1) = [(p.oracle(), p.oracle().bodies[0]) for p in (fast, public)]
    assert (tuple(b0.position), b0.angle) == (tuple(b1.position), b1.angle) == ((0.3, -0.2), 0.7)
    assert [s.bb for s in o0.shapes[0]] == [s.bb for s in o1.shapes[0]]  # reindexed
    # a robot driven into the wall stalls on either path, at the same pose
    old = np.array([[0.5, 0.0, 0.0]])
    for new in ([[0.85, 0.0, 0.0]], [[0.95, 0.0, 0.0]]):
        a, b = fast.move(old, np.array(new)), public.move(old, np.array(new))
        assert a[0].tolist() == b[0].tolist() and a[1].tolist() == b[1].tolist()
    assert fast.move(old, np.array([[0.95, 0.0, 0.0]]))[1].tolist() == [True]


def test_threading_has_its_pre_join_exit_hook_and_it_runs_before_the_join():
    assert callable(threading._register_atexit)
    code = (
        "import threading\n"
        "from zenstage.proxies.zenoh_transport import before_threads_join\n"
        "done = threading.Event()\n"
        "threading.Thread(target=done.wait).start()  # not a daemon: joined at exit\n"
        "before_threads_join(done.set)\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr  # with a later hook the join would wait for ever


def test_numba_probes_for_blas_and_cffi_where_jit_hides_them():
    """``casters/jit.py`` imports numba with scipy.linalg and cffi hidden from the two modules
    that probe for them (``jit.HIDDEN``): in a fresh interpreter neither package is loaded,
    both probes said "not installed", a kernel still runs, and ``np.dot`` still compiles."""
    probe = (
        "import sys\n"
        "import numpy as np\n"
        "from zenstage.server.casters import jit, trig\n"
        "nb = jit.numba()\n"
        "assert trig.cos_sin(np.zeros(100))[0].tolist() == [1.0] * 100\n"
        "import numba.core.typing.cffi_utils as cu, numba.np.arraymath as am\n"
        "assert set(jit.HIDDEN) == {am.__name__, cu.__name__}\n"
        "assert not am._HAVE_BLAS and not cu.SUPPORTED\n"
        "assert not {'scipy.linalg', 'cffi'} & sys.modules.keys(), sorted(sys.modules)\n"
        "dot = nb.njit(lambda a: np.dot(a, a))\n"
        "assert dot(np.ones(3)) == 3.0 and 'scipy.linalg' in sys.modules\n"
    )
    r = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
