"""The in-process executor's Ctrl-C: the task in hand finishes and its result is kept."""

from __future__ import annotations

import os
import signal

import pytest
from zenstage.tools.jobs.executors import Executor


def _presses(n: int):
    def task(t: dict) -> dict:
        for _ in range(n):
            os.kill(os.getpid(), signal.SIGINT)  # delivered before os.kill returns
        return {"i": t["i"], "done": True}

    return task


def test_a_ctrl_c_lets_the_task_in_hand_finish_then_stops(capsys):
    got = []
    with pytest.raises(KeyboardInterrupt):
        for r in Executor().imap(_presses(1), [{"i": 0}, {"i": 1}, {"i": 2}]):
            got.append(r)
    assert got == [{"i": 0, "done": True}]  # finished and yielded, nothing after it ran
    assert "stopping after the task in hand" in capsys.readouterr().err
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # handler restored


def test_a_second_ctrl_c_stops_at_once():
    got = []
    with pytest.raises(KeyboardInterrupt):
        for r in Executor().imap(_presses(2), [{"i": 0}]):
            got.append(r)
    assert got == []
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_without_ctrl_c_every_task_runs():
    assert [r["i"] for r in Executor().imap(_presses(0), [{"i": i} for i in range(3)])] == [0, 1, 2]
