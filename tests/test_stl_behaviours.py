"""Each behaviour type's wheel speeds (psi/s), and the randomness drawn from the seed."""

from __future__ import annotations

import numpy as np
import pytest
from zenstage.client.stl.behaviours import wheel_speeds
from zenstage.client.stl.genome import Behaviour
from zenstage.client.stl.sensing import BLOB_CENTRE, BLOB_LEFT, BLOB_RIGHT


def b(T: int, S: int = 400, F: int = 0, A: int = 0, D: int = 1, Rf: int = 0, Ra: int = 0):
    return Behaviour(0, T, S, F, A, D, Rf, Ra, 50.0)


def rng() -> np.random.Generator:
    return np.random.default_rng(7)


def test_wander_one_way():
    assert wheel_speeds(b(1, F=0, A=50, D=1), rng()) == (400, 400)  # never turns
    assert wheel_speeds(b(1, F=100, A=50, D=1), rng()) == (200, 400)  # left wheel slowed 50 %
    assert wheel_speeds(b(1, F=100, A=25, D=2), rng()) == (400, 300)  # right wheel slowed 25 %


def test_wander_both_ways():
    # F 100: always turns; Rf 100: always right, slowing the right wheel by Ra
    assert wheel_speeds(b(2, F=100, A=10, Rf=100, Ra=75), rng()) == (400, 100)
    # Rf 0: always left, slowing the left wheel by A
    assert wheel_speeds(b(2, F=100, A=10, Rf=0, Ra=75), rng()) == (360, 400)
    assert wheel_speeds(b(2, F=0, A=10, Rf=50, Ra=75), rng()) == (400, 400)


def test_wander_frequencies_follow_F_and_Rf():
    r = np.random.default_rng(11)
    out = [wheel_speeds(b(2, S=537, F=80, A=51, Rf=37, Ra=76), r) for _ in range(20000)]
    straight = sum(o == (537, 537) for o in out) / len(out)
    right = sum(o == (537, pytest.approx(537 * 0.24)) for o in out) / len(out)
    left = sum(o == (pytest.approx(537 * 0.49), 537) for o in out) / len(out)
    # the paper's example line: turning 80 % of the time, right 37 % of those turns
    assert straight == pytest.approx(0.20, abs=0.01)
    assert right == pytest.approx(0.80 * 0.37, abs=0.01)
    assert left == pytest.approx(0.80 * 0.63, abs=0.01)


def test_turn_forwards():
    assert wheel_speeds(b(3, S=300, A=60, D=1), rng()) == (120, 300)
    assert wheel_speeds(b(3, S=300, A=60, D=2), rng()) == (300, 120)


def test_turn_on_the_spot():
    assert wheel_speeds(b(4, S=250, D=1), rng()) == (-250, 250)
    assert wheel_speeds(b(4, S=250, D=2), rng()) == (250, -250)


def test_turn_backwards():
    assert wheel_speeds(b(5, S=300, A=50, D=1), rng()) == (-150, -300)
    assert wheel_speeds(b(5, S=300, A=50, D=2), rng()) == (-300, -150)
    assert wheel_speeds(b(5, S=300, A=0, D=2), rng()) == (-300, -300)


def test_track_target():
    t = b(6, S=500, A=40)
    assert wheel_speeds(t, rng(), BLOB_LEFT) == (300, 500)  # slow the left wheel: turn left
    assert wheel_speeds(t, rng(), BLOB_RIGHT) == (500, 300)
    assert wheel_speeds(t, rng(), BLOB_CENTRE) == (500, 500)
    assert wheel_speeds(t, rng(), None) == (500, 500)


def test_same_seed_same_choices():
    beh = b(2, F=50, A=50, Rf=50, Ra=50)
    r1, r2 = np.random.default_rng(5), np.random.default_rng(5)
    assert [wheel_speeds(beh, r1) for _ in range(100)] == [
        wheel_speeds(beh, r2) for _ in range(100)
    ]
