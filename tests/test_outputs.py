"""Outputs go where the user says: no command's default output is a file git tracks.

Run from the project's root as the README shows, ``zenstage calibrate --runs 10`` wrote into
the shipped ``results/calibration/`` (and its set files with absolute paths). Every command's
default output is checked here against ``git ls-files`` (only the command naming a shipped
folder, such as ``--out results/``, writes there), and what the README's commands write in the
root is git-ignored. Cheap: the parser's defaults and git, no runs.
"""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pytest
from conftest import ROOT
from zenstage.tools.cli import build_parser
from zenstage.tools.experiment.runs import shown

pytestmark = pytest.mark.skipif(
    not (ROOT / ".git").exists() or shutil.which("git") is None, reason="needs a git checkout"
)

#: (the command line, the option that names its output)
DEFAULT_OUTPUTS = (
    (["experiment"], "out"),
    (["calibrate"], "out"),
    (["evolve"], "out"),
    (["demo"], "output"),
    (["render", "worlds/s1.world"], "output"),
)
#: What the README's commands write where they run (its "Using it" and "Watching a run").
README_OUTPUTS = ("run.jsonl", "run.mcap", "run.rrd", "my-genome.txt", "s3.png", "demo-trail.png")


def _git(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(["git", *args], cwd=ROOT, capture_output=True, text=True, timeout=30)


def _default(argv: list[str], dest: str) -> str:
    return str(getattr(build_parser().parse_args(argv), dest))


@pytest.mark.parametrize(("argv", "dest"), DEFAULT_OUTPUTS, ids=lambda v: str(v))
def test_no_default_output_is_a_tracked_path(argv, dest):
    out = _default(argv, dest)
    assert not Path(out).is_absolute()
    tracked = _git("ls-files", "--", out).stdout.split()
    assert tracked == [], f"zenstage {argv[0]} writes into tracked {out} by default: {tracked}"


@pytest.mark.parametrize("command", ["experiment", "calibrate"])
def test_the_experiment_and_the_calibration_default_to_an_ignored_folder(command):
    out = _default([command], "out")
    assert _git("check-ignore", "-q", f"{out}/runs.jsonl").returncode == 0, out
    assert not out.startswith("results")


def test_what_the_readme_commands_write_is_ignored():
    for name in (*README_OUTPUTS, "results/paper/runs.jsonl", "my-genome.txt.checkpoint"):
        assert _git("check-ignore", "-q", name).returncode == 0, f"{name} is not git-ignored"


def test_records_keep_paths_relative_to_the_project_or_the_output_folder(tmp_path):
    assert shown(ROOT / "genomes" / "epuck-evolved.txt") == "genomes/epuck-evolved.txt"
    assert shown(tmp_path / "set-0.txt", tmp_path) == "set-0.txt"
    assert shown(tmp_path / "a" / "set-0.txt", tmp_path) == "a/set-0.txt"
    assert shown(tmp_path / "g.txt") == str(tmp_path / "g.txt")  # elsewhere: as it is
