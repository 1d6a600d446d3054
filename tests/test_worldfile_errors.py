"""Malformed world files give one exact ``file:line:col: what was expected`` line, no traceback.

Golden cases load the fixtures under ``tests/data/bad/`` (one small file per case) in-process and
compare ``str(WorldFileError)``; a representative subset also goes through the real ``zenstage``
command, which must exit 2 with exactly that line on stderr. Warnings (unused properties, unknown
or unsimulated model types) leave the world loadable. A seeded fuzz mutates Stage's
``simple.world`` and its includes: every mutant loads or raises WorldFileError, nothing else.
"""

from __future__ import annotations

import random
import re
import shutil
import subprocess
import traceback
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest
from conftest import STAGE_WORLDS, run_cli
from zenstage.server.sim import world
from zenstage.server.sim.models.model import Model
from zenstage.server.sim.worldfile import WorldFileError

BAD = Path(__file__).resolve().parent / "data" / "bad"
STAGE = STAGE_WORLDS
STAGE_TEXT_FILES = ("simple.world", "pioneer.inc", "map.inc", "sick.inc")
CLI_TIMEOUT = 60

# (fixture, golden message). ``{path}`` is the fixture's absolute path as passed to load(),
# ``{dir}`` its directory (for errors located in, or naming, another file).
GOLDEN = [
    ("unclosed_paren.world", "{path}:6:1: expected ')' to close 'model' opened at {path}:2:1"),
    ("stray_paren.world", "{path}:3:1: expected a property name or a model type, got ')'"),
    (
        "tuple_bare_word.world",
        "{path}:2:16: expected a number, a \"string\" or ']' in tuple 'pose', got 'two'",
    ),
    (
        "bare_word_value.world",
        "{path}:2:14: expected a number, a \"string\" or a [tuple] after 'color', got 'red'",
    ),
    ("unterminated_string.world", '{path}:3:8: unterminated string (expected a closing ")'),
    ("unexpected_brace.world", "{path}:2:6: unexpected character '{{'"),
    ("unexpected_at.world", "{path}:2:21: unexpected character '@'"),
    ("malformed_number.world", "{path}:2:14: malformed number '1m'"),
    ("number_out_of_range.world", "{path}:2:14: number 1e400 is out of range"),
    (
        "length_out_of_range.world",
        "{path}:2:14: length 20000 m in 'pose' is out of range (at most 10000 m)",
    ),
    (
        "unclosed_tuple.world",
        "{path}:3:1: expected ']' to close tuple 'pose' opened at {path}:2:13, got end of file",
    ),
    (
        "missing_include.world",
        '{path}:2:9: cannot open include file "does_not_exist.inc" '
        "(looked for {dir}/does_not_exist.inc)",
    ),
    (
        "include_not_string.world",
        "{path}:2:9: expected a \"file name\" after include, got 'map.inc'",
    ),
    (
        "include_cycle_a.world",
        '{dir}/include_cycle_b.inc:2:9: include cycle: "include_cycle_a.world" '
        "(include_cycle_a.world -> include_cycle_b.inc -> include_cycle_a.world)",
    ),
    (
        "error_in_include.world",
        "{dir}/error_in_include.inc:5:1: expected ']' to close tuple 'size' opened at "
        "{dir}/error_in_include.inc:4:8, got ')'",
    ),
    ("missing_body_paren.world", "{path}:3:1: expected '(' after 'position', got 'model'"),
    ("include_in_model.world", "{path}:3:3: 'include' is only allowed at the top level"),
    (
        "define_unknown_parent.world",
        "{path}:2:12: unknown parent type 'gizmo' in define box "
        "(expected a Stage model type or an earlier define)",
    ),
    (
        "define_missing_paren.world",
        "{path}:2:18: expected '(' after define box, got 'size'",
    ),
    (
        "define_at_eof.world",
        "{path}:2:7: expected a new type name after define, got end of file",
    ),
    ("define_cycle.world", "{path}:4:10: define a derives from itself (through 'b')"),
    ("define_contains_itself.world", "{path}:4:3: define box contains itself"),
    ("block_too_few_points.world", "{path}:6:5: a block needs at least 3 points, got 2"),
    (
        "block_missing_point.world",
        "{path}:4:3: block declares 4 points but point[3] is missing",
    ),
    (
        "block_fractional_points.world",
        "{path}:2:22: expected an integer for 'points', got 3.5",
    ),
    ("unknown_colour.world", '{path}:2:8: unknown colour "bluish" (expected an X11 name)'),
    ("string_for_number.world", "{path}:2:14: expected a number for 'size', got \"a\""),
    ("negative_size.world", "{path}:2:8: size must be positive in x and y"),
    ("zero_size.world", "{path}:2:8: size must be positive in x and y"),
    ("bad_drive.world", '{path}:2:11: drive must be "diff", "omni" or "car", got "tank"'),
    (
        "bad_localization.world",
        '{path}:2:11: localization must be "gps" or "odom", got "beacons"',
    ),
    ("unit_length_inch.world", '{path}:2:1: unit_length must be "m", "cm" or "mm", got "inch"'),
    (
        "unit_angle_grad.world",
        '{path}:2:1: unit_angle must be "degrees" or "radians", got "grad"',
    ),
    ("duplicate_name.world", '{path}:3:8: duplicate model name "box"'),
    (
        "sensor_outside_ranger.world",
        "{path}:4:3: a sensor must be inside a ranger, not a position",
    ),
    (
        "missing_bitmap.world",
        '{path}:2:21: cannot open bitmap file "no_such_map.png" (looked for {dir}/no_such_map.png)',
    ),
    (
        "not_an_image.world",
        "{path}:2:21: cannot read bitmap {dir}/not_an_image.pgm "
        "(expected an image file OpenCV can read)",
    ),
    ("block_top_level.world", "{path}:2:1: 'block' must be inside a model"),
    ("sensor_top_level.world", "{path}:2:1: 'sensor' must be inside a model"),
    ("window_in_model.world", "{path}:2:8: 'window' must be at the top level"),
    ("interval_sim_zero.world", "{path}:2:1: interval_sim must be positive (ms)"),
    (
        "bad_sensor_range.world",
        "{path}:2:17: range must be [min max] with 0 <= min <= max, max > 0",
    ),
    ("sensor_too_many_samples.world", "{path}:2:17: samples must be at most 100000, got 1000000"),
    (
        "camera_resolution_too_big.world",
        "{path}:2:9: resolution must be [width height] in whole pixels from 1 to 4096",
    ),
    (
        "blobfinder_image_fraction.world",
        "{path}:2:13: image must be [width height] in whole pixels from 1 to 4096",
    ),
]

#: Cases also run through the ``zenstage render`` command.
CLI_CASES = (
    "unclosed_paren.world",
    "unterminated_string.world",
    "unexpected_brace.world",
    "include_cycle_a.world",
    "block_missing_point.world",
    "string_for_number.world",
    "bad_drive.world",
    "duplicate_name.world",
    "missing_bitmap.world",
    "sensor_top_level.world",
)


def golden(fixture: str, template: str) -> tuple[str, str]:
    path = str(BAD / fixture)
    return path, template.format(path=path, dir=str(BAD))


def load_error(path: str) -> str:
    with pytest.raises(WorldFileError) as excinfo:
        world.load(path)
    return str(excinfo.value)


def run_cli_many(jobs: list[tuple[list[str], Path]]) -> list[subprocess.CompletedProcess]:
    """Run several ``zenstage`` commands concurrently (each one pays the import cost)."""
    with ThreadPoolExecutor(max_workers=4) as pool:
        return list(pool.map(lambda j: run_cli(*j[0], cwd=j[1], timeout=CLI_TIMEOUT), jobs))


def test_enough_distinct_cases() -> None:
    assert len(GOLDEN) >= 14
    assert len({f for f, _ in GOLDEN}) == len(GOLDEN)
    assert len({t for _, t in GOLDEN}) >= len(GOLDEN) - 1  # negative and zero size share one


@pytest.mark.parametrize(("fixture", "template"), GOLDEN, ids=[f for f, _ in GOLDEN])
def test_golden_message(fixture: str, template: str) -> None:
    path, expected = golden(fixture, template)
    assert load_error(path) == expected


# -- through the command ---------------------------------------------------------------------
@pytest.fixture(scope="module")
def cli_results(tmp_path_factory) -> dict[str, subprocess.CompletedProcess]:
    out = tmp_path_factory.mktemp("cli")
    jobs = [(["render", str(BAD / f), "-o", str(out / f"{f}.png")], out) for f in CLI_CASES]
    return dict(zip(CLI_CASES, run_cli_many(jobs), strict=True))


@pytest.mark.slow
@pytest.mark.parametrize("fixture", CLI_CASES)
def test_cli_prints_one_line(fixture: str, cli_results) -> None:
    template = dict(GOLDEN)[fixture]
    _, expected = golden(fixture, template)
    r = cli_results[fixture]
    assert "Traceback" not in r.stderr
    assert r.returncode == 2, r.stderr
    assert r.stderr.splitlines() == [expected]
    assert r.stderr == expected + "\n"
    assert "wrote" not in r.stdout


@pytest.mark.slow
def test_cli_loads_simple_world(tmp_path: Path) -> None:
    r = run_cli("render", str(STAGE / "simple.world"), "-o", str(tmp_path / "s.png"), cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert r.stderr == ""
    assert (tmp_path / "s.png").stat().st_size > 0


# -- generated cases -------------------------------------------------------------------------
def test_deep_nesting(tmp_path: Path) -> None:
    p = tmp_path / "deep.world"
    p.write_text("model(" * 150 + ")" * 150 + "\n")
    assert load_error(str(p)) == f"{p}:1:601: models nested more than 100 deep"


def test_moderate_nesting_loads(tmp_path: Path) -> None:
    p = tmp_path / "nested.world"
    p.write_text("model(" * 20 + ")" * 20 + "\n")
    assert len(world.load(str(p)).models) == 20


def test_define_nested_instances_load(tmp_path: Path) -> None:
    """The same define inside an instance of itself is fine when written in the world."""
    p = tmp_path / "box.world"
    p.write_text('define box model( size [1 1 1] )\nbox( name "a" box( name "b" ) )\n')
    w = world.load(str(p))
    assert w.by_name["b"].parent is w.by_name["a"]


def test_error_in_redefined_macro_chain(tmp_path: Path) -> None:
    """A redefinition that makes a body contain itself through another define."""
    p = tmp_path / "loop.world"
    p.write_text("define foo model( )\ndefine bar model( foo( ) )\ndefine foo bar( )\nfoo( )\n")
    assert load_error(str(p)) == f"{p}:2:19: define bar contains itself (through 'foo')"


def test_unreadable_world_file(tmp_path: Path) -> None:
    p = tmp_path / "nope.world"
    msg = load_error(str(p))
    assert msg == f"{p}: cannot read world file: No such file or directory"


@pytest.mark.slow
def test_cli_missing_world_file(tmp_path: Path) -> None:
    p = tmp_path / "nope.world"
    r = run_cli("render", str(p), "-o", str(tmp_path / "o.png"), cwd=tmp_path)
    assert r.returncode == 2
    assert r.stderr == f"{p}: cannot read world file: No such file or directory\n"


# -- warnings ---------------------------------------------------------------------------------
def warnings_of(fixture: str) -> tuple[str, world.World, list[str]]:
    path = str(BAD / fixture)
    w = world.load(path)
    return path, w, [str(x) for x in w.wf.warnings]


def test_warning_unused_property() -> None:
    path, w, warns = warnings_of("warn_unused_property.world")
    assert warns == [f"{path}:5: warning: property [laser_return2] is defined but not used"]
    assert "box" in w.by_name


def test_warning_extra_tuple_values_are_ignored_as_stage_does() -> None:
    # Stage reads the first values of a tuple and ignores the rest (irobot.inc's 4-value size)
    path, w, warns = warnings_of("too_many_values.world")
    assert warns == [f"{path}:2: warning: 'pose' has 5 values; only the first 4 are used"]
    (m,) = w.models
    assert m.pose2d == (1.0, 2.0, 0.0)


def test_warning_unknown_model_type() -> None:
    path, w, warns = warnings_of("warn_unknown_type.world")
    assert warns == [
        f"{path}:2: warning: unknown model type 'gizmo'; loaded as a plain model (no device)"
    ]
    m = w.by_name["thing"]
    assert type(m) is Model
    assert m.kind == "model"
    assert m.pose2d == (1.0, 1.0, 0.0)
    assert m.has_body


def test_warning_unsimulated_types() -> None:
    path, w, warns = warnings_of("warn_unsimulated.world")
    assert warns == [
        f"{path}:2: warning: model type 'gripper' is not simulated by zenstage; "
        "loaded as a plain model",
        f"{path}:3: warning: model type 'fiducial' is not simulated by zenstage; "
        "loaded as a plain model",
    ]
    for name, kind in (("grip", "gripper"), ("fid", "fiducial")):
        m = w.by_name[name]
        assert type(m) is Model
        assert m.kind == kind


@pytest.mark.slow
def test_cli_prints_warnings_and_renders(tmp_path: Path) -> None:
    fixture = "warn_unused_property.world"
    out = tmp_path / "w.png"
    r = run_cli("render", str(BAD / fixture), "-o", str(out), cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    path = BAD / fixture
    assert r.stderr == f"{path}:5: warning: property [laser_return2] is defined but not used\n"
    assert out.stat().st_size > 0


def test_simple_world_has_no_warnings() -> None:
    w = world.load(str(STAGE / "simple.world"))
    assert [str(x) for x in w.wf.warnings] == []
    assert {"cave", "r0", "r1"} <= set(w.by_name)


# -- fuzz -------------------------------------------------------------------------------------
FUZZ_SEED = 1234
FUZZ_COUNT = 1000
FUZZ_CLI_COUNT = 20
FUZZ_ALPHABET = '()[]"#{}@ \n0123456789abcdefghijklmnopqrstuvwxyz'


def _mutate_once(rng: random.Random, text: str) -> str:
    lines = text.splitlines(keepends=True)
    op = rng.randrange(6)
    if op == 0:  # delete one to three consecutive tokens
        toks = list(re.finditer(r"\S+", text))
        if toks:
            k = rng.randrange(len(toks))
            end = toks[min(len(toks) - 1, k + rng.randrange(3))].end()
            return text[: toks[k].start()] + text[end:]
    if op == 1 and text:  # delete a character range
        a = rng.randrange(len(text))
        return text[:a] + text[a + rng.randint(1, 40) :]
    if op == 2 and lines:  # duplicate a line
        i = rng.randrange(len(lines))
        return "".join(lines[: i + 1] + [lines[i]] + lines[i + 1 :])
    if op == 3:  # insert random characters
        a = rng.randrange(len(text) + 1)
        ins = "".join(rng.choice(FUZZ_ALPHABET) for _ in range(rng.randint(1, 4)))
        return text[:a] + ins + text[a:]
    if op == 4 and len(lines) > 1:  # swap two lines
        i, j = rng.sample(range(len(lines)), 2)
        lines[i], lines[j] = lines[j], lines[i]
        return "".join(lines)
    return text[: rng.randrange(len(text) + 1)]  # truncate


def _mutants(root: Path) -> list[tuple[Path, str, str]]:
    """(world path, mutated file name, mutated text) for each mutant, each in its own folder."""
    originals = {n: (STAGE / n).read_text() for n in STAGE_TEXT_FILES}
    rng = random.Random(FUZZ_SEED)
    out = []
    for k in range(FUZZ_COUNT):
        target = rng.choice(("simple.world",) * 3 + STAGE_TEXT_FILES[1:])
        text = originals[target]
        for _ in range(rng.randint(1, 3)):
            text = _mutate_once(rng, text)
        d = root / f"m{k:03d}"
        (d / "bitmaps").mkdir(parents=True)
        shutil.copy(STAGE / "bitmaps" / "cave.png", d / "bitmaps" / "cave.png")
        for n, t in originals.items():
            (d / n).write_text(text if n == target else t)
        out.append((d / "simple.world", target, text))
    return out


def _load_outcome(path: Path) -> tuple[str, str]:
    """('ok', '') / ('error', message) / ('crash', traceback)."""
    try:
        world.load(str(path))
    except WorldFileError as e:
        return "error", str(e)
    except Exception:
        return "crash", traceback.format_exc()
    return "ok", ""


@pytest.fixture(scope="module")
def fuzz(tmp_path_factory) -> list[tuple[Path, str, str, str, str]]:
    root = tmp_path_factory.mktemp("fuzz")
    return [(p, target, text, *_load_outcome(p)) for p, target, text in _mutants(root)]


@pytest.mark.slow
def test_fuzz_never_crashes(fuzz) -> None:
    crashes = [f for f in fuzz if f[3] == "crash"]
    if crashes:
        p, target, text, _, tb = crashes[0]
        print(f"--- mutant {p} (mutated {target}) ---\n{text}\n--- end of mutant ---")
        pytest.fail(f"{len(crashes)} of {len(fuzz)} mutants crashed; first:\n{tb}")
    kinds = [f[3] for f in fuzz]
    # the fuzz must exercise both outcomes to mean anything
    assert kinds.count("error") >= FUZZ_COUNT // 5
    assert kinds.count("ok") >= FUZZ_COUNT // 10


@pytest.mark.slow
def test_fuzz_errors_are_one_line_with_a_sane_location(fuzz) -> None:
    pat = re.compile(r"^(?P<path>/[^:]+):(?P<line>\d+):(?P<col>\d+): \S")
    for p, _target, _text, kind, msg in fuzz:
        if kind != "error":
            continue
        assert "\n" not in msg, msg
        m = pat.match(msg)
        assert m, f"{msg!r} has no file:line:col"
        f = Path(m["path"])
        assert f.parent == p.parent, msg
        n_lines = len(f.read_text().split("\n"))
        assert 1 <= int(m["line"]) <= n_lines, msg


@pytest.mark.slow
def test_fuzz_through_cli(fuzz) -> None:
    step = len(fuzz) // FUZZ_CLI_COUNT
    picked = fuzz[::step][:FUZZ_CLI_COUNT]
    jobs = [(["render", str(p), "-o", str(p.with_suffix(".png"))], p.parent) for p, *_ in picked]
    for (p, target, text, kind, msg), r in zip(picked, run_cli_many(jobs), strict=True):
        where = f"mutant {p} (mutated {target}):\n{text}\nstderr:\n{r.stderr}"
        assert "Traceback" not in r.stderr, where
        assert r.returncode in (0, 2), where
        if kind == "error":
            assert r.returncode == 2, where
            assert r.stderr == msg + "\n", where
        else:
            assert kind == "ok", where
            assert r.returncode == 0, where
            assert all(": warning: " in line for line in r.stderr.splitlines()), where
