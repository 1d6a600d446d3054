"""The genetic sequence file: parsing, writing, and file:line errors for every malformed input."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from zenstage.client.stl import genome

DATA = Path(__file__).resolve().parent / "data" / "stl"

SMALL = """# two sets
set 0 120 0
0 2 537 80 51 2 37 76 50   # the paper's example line
1 6 400 0 50 2 0 0 60
2 3 300 0 60 1 0 0 70
3 1 300 0 0 2 0 0 40
4 3 300 0 60 2 0 0 70
5 5 300 0 50 2 0 0 55
6 1 300 0 0 2 0 0 45
7 5 300 0 50 1 0 0 65

set 1 150 1
7 4 250 0 0 2 0 0 10
6 4 250 0 0 1 0 0 20
5 4 250 0 0 1 0 0 30
4 4 250 0 0 2 0 0 40
3 4 250 0 0 1 0 0 50
2 4 250 0 0 1 0 0 60
1 6 250 0 10 2 0 0 70
0 1 250 10 10 1 0 0 80
"""


def test_parse_small_file():
    g = genome.parse(SMALL, "small.genome")
    assert g.n == 2
    s0, s1 = g.sets
    assert (s0.index, s0.task_time, s0.collisions) == (0, 120.0, 0)
    assert (s1.index, s1.task_time, s1.collisions) == (1, 150.0, 1)
    b = s0.behaviours[0]
    assert (b.antigen, b.T, b.S, b.F, b.A, b.D, b.Rf, b.Ra, b.score) == (
        0,
        2,
        537,
        80,
        51,
        2,
        37,
        76,
        50.0,
    )
    # set 1 is written in reverse antigen order: behaviours come back ordered by antigen
    assert [x.antigen for x in s1.behaviours] == list(range(8))
    assert s1.behaviours[0].score == 80.0 and s1.behaviours[7].score == 10.0


def test_write_then_read_round_trips(tmp_path: Path):
    g = genome.parse(SMALL, "small.genome")
    out = tmp_path / "out.genome"
    genome.write(out, g.sets, comment="written by a test")
    again = genome.read(out)
    assert again.sets == g.sets
    assert out.read_text().startswith("# written by a test\n")


def test_fixtures_parse():
    for name in ("pioneer-s1.genome", "epuck-training.genome"):
        g = genome.read(DATA / name)
        assert g.n == 5
        assert all(len(s.behaviours) == 8 for s in g.sets)


def test_random_genome_is_legal_and_seeded():
    a = genome.random_genome(np.random.default_rng(4), 3)
    b = genome.random_genome(np.random.default_rng(4), 3)
    assert a == b
    text = genome.format_genome(a.sets)
    assert genome.parse(text).sets == a.sets


def _lines(text: str) -> list[str]:
    return text.splitlines()


def _replace(line_no: int, new: str) -> str:
    lines = _lines(SMALL)
    lines[line_no - 1] = new
    return "\n".join(lines) + "\n"


@pytest.mark.parametrize(
    ("line_no", "text", "expected"),
    [
        (3, "0 2 537 80 51 2 37 76", "expected a behaviour line of 9 numbers"),
        (3, "0 2 537 80 51 2 37 76 50 9", "got 10 fields"),
        (3, "0 2 fast 80 51 2 37 76 50", "expected S as an integer, got 'fast'"),
        (3, "0 7 537 80 51 2 37 76 50", "expected T in 1..6, got 7"),
        (3, "0 2 1537 80 51 2 37 76 50", "expected S in 50..1000, got 1537"),
        (3, "0 2 537 101 51 2 37 76 50", "expected F in 0..100, got 101"),
        (3, "0 2 537 80 51 3 37 76 50", "expected D in 1..2, got 3"),
        (3, "0 2 537 80 51 2 37 76 150", "expected score in 0..100, got 150"),
        (3, "8 2 537 80 51 2 37 76 50", "expected antigen in 0..7, got 8"),
        (2, "set 0 120", "expected 'set <index> <task_time_s> <collisions>'"),
        (2, "set 0 soon 0", "expected the task time (s) as a number, got 'soon'"),
        (2, "set 0 120 -1", "expected collisions >= 0, got -1"),
        (2, "set 0 0 0", "expected a task time or collisions above 0"),
        (2, "set 3 120 0", "expected set index 0, got 3"),
        (3, "0 2 537 80 51 2 37 76 nan", "expected score as a finite number"),
    ],
)
def test_malformed_lines_name_file_and_line(line_no: int, text: str, expected: str):
    with pytest.raises(genome.GenomeError) as e:
        genome.parse(_replace(line_no, text), "bad.genome")
    msg = str(e.value)
    assert msg.startswith(f"bad.genome:{line_no}: "), msg
    assert expected in msg
    assert "\n" not in msg


def test_missing_antigen_is_an_error():
    lines = _lines(SMALL)
    del lines[5]  # set 0's antigen 3
    with pytest.raises(genome.GenomeError) as e:
        genome.parse("\n".join(lines), "miss.genome")
    msg = str(e.value)
    # reported where the set ends (the next header, now line 11)
    assert msg.startswith("miss.genome:11: "), msg
    assert "set 0 (line 2)" in msg and "missing 3" in msg


def test_missing_antigen_in_last_set_points_past_the_end():
    lines = _lines(SMALL)[:-1]  # drop set 1's antigen 0
    with pytest.raises(genome.GenomeError) as e:
        genome.parse("\n".join(lines) + "\n", "end.genome")
    assert str(e.value).startswith("end.genome:20: ")
    assert "missing 0" in str(e.value)


def test_antigen_twice_is_an_error():
    text = _replace(6, "2 3 300 0 60 1 0 0 70")  # set 0: antigen 3's line becomes a second 2
    with pytest.raises(genome.GenomeError) as e:
        genome.parse(text, "dup.genome")
    msg = str(e.value)
    assert msg.startswith("dup.genome:6: ")
    assert "antigen 2 of set 0 is already on line 5" in msg


def test_behaviour_before_header_and_empty_file():
    with pytest.raises(genome.GenomeError, match=r"^x\.genome:2: expected a header"):
        genome.parse("# nothing yet\n0 2 537 80 51 2 37 76 50\n", "x.genome")
    with pytest.raises(genome.GenomeError, match=r"^e\.genome:1: expected at least one"):
        genome.parse("# only a comment\n", "e.genome")


def test_read_missing_file(tmp_path: Path):
    with pytest.raises(genome.GenomeError, match="no such file"):
        genome.read(tmp_path / "nope.genome")
