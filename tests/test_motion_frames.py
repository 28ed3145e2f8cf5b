"""Motion frames: loading, located validation errors, round trips, binding and compiling."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cbmc import ConfigurationError, Observation, Pose, motionframes
from cbmc.cli import main
from cbmc.errors import CbmcError
from cbmc.kinematics import KinematicState
from cbmc.motion_frame import (
    BindError,
    BoundValueError,
    MotionFrameError,
    MotionFrameLoader,
    Param,
    check_param,
    compile_motion_frame,
    dump_motion_frame,
    load_motion_frame,
    parse_motion_frame,
    save_motion_frame,
)
from cbmc.robots import FloatingObject, configuration_from_pose
from cbmc.runner.episode import load_bounds
from cbmc.runner.held import held_container
from cbmc.tasks import PouringTasks

DATA = Path(__file__).parent / "data" / "motionframes"
POUR = Path(str(motionframes.directory() / "pour.yaml"))
LOCATED = re.compile(r"^.+:\d+:\d+: .+; .+$")

PAPER_CUP = held_container("paper002-cup")


# -- the shipped frame ---------------------------------------------------------------------------
def test_pour_has_three_phases_of_fourteen_parameters_each():
    frame = load_motion_frame(POUR)
    assert [p.name for p in frame.phases] == [
        "move-above-pancakemaker",
        "tilt-bottle-down",
        "tilt-bottle-back",
    ]
    params = frame.parameters()
    for phase in frame.phases:
        own = [name for name in params if name.startswith(phase.name + "/")]
        assert len(own) == 14, own  # Sec. IV-D: 9 relative positions, 4 velocities, 1 wait
    # eq. 15 for phases 1 and 3 ([e1; e3]), eq. 16 for phase 2 ([e2; e3])
    controlled = [[c.name for c in p.constraints if c.controlled] for p in frame.phases]
    assert all("cup-bottom-above-maker" in names for names in (controlled[0], controlled[2]))
    assert "cup-top-above-maker" in controlled[1] and "cup-bottom-above-maker" not in controlled[1]
    assert all(len(names) == 6 for names in controlled)
    # the top centre is the held container's height up its axis: paper 002's 10.8 cm
    assert frame.object("cup").frame("top-center").offset == (0.0, 0.0, "height")
    assert frame.object("cup").origin_offset("top-center", PAPER_CUP.height) == (0.0, 0.0, 0.108)


def test_pour_matches_the_json_schema():
    jsonschema = pytest.importorskip("jsonschema")
    schema = json.loads((POUR.parent / "schema.json").read_text())
    jsonschema.Draft202012Validator.check_schema(schema)
    jsonschema.validate(yaml.safe_load(POUR.read_text()), schema)
    jsonschema.validate(yaml.safe_load((DATA / "minimal.yaml").read_text()), schema)
    bad = yaml.safe_load((DATA / "bad-unknown-key.yaml").read_text())
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(bad, schema)


@pytest.mark.parametrize(
    "path", [POUR, DATA / "minimal.yaml", DATA / "streamed.yaml"], ids=lambda p: p.name
)
def test_round_trip_gives_an_equal_frame(path, tmp_path):
    frame = load_motion_frame(path)
    save_motion_frame(frame, tmp_path / "copy.yaml")
    assert load_motion_frame(tmp_path / "copy.yaml") == frame


def test_round_trip_of_a_bound_frame():
    bound = load_motion_frame(POUR).bind({}, use_defaults=True)
    assert bound.is_bound
    assert parse_motion_frame(dump_motion_frame(bound)) == bound


# -- one bad file per error class, with the line and column it must name ---------------------------
BAD_FILES = [
    ("bad-yaml-syntax.yaml", 26, 28, "missing ']' to close the [...] list that starts at 26:17"),
    (
        "bad-indent-key.yaml",
        21,
        6,
        "bad indentation of a mapping entry (in the mapping that starts at 17:5)",
    ),
    (
        "bad-indent-item.yaml",
        27,
        6,
        "bad indentation of a list item (in the mapping that starts at 17:5)",
    ),
    ("bad-missing-colon.yaml", 19, 7, "missing ':' after the key on this line"),
    ("bad-not-utf8.yaml", 2, 22, "byte 0xe4 is not UTF-8"),
    (
        "bad-quoted-number.yaml",
        20,
        27,
        "max-trans-velocity is the text '0.5', not a number (write 0.5 without quotes); "
        "a maximum translational velocity: a number in [0, 10] m/s",
    ),
    ("bad-quoted-number.yaml", 32, 16, "timeout is the text '5.0', not a number"),
    (
        "bad-huge-bound.yaml",
        26,
        24,
        "bounds max is 1e+308 > 10; a relative-position bound: a number in [-10, 10] m",
    ),
    ("bad-huge-times.yaml", 31, 25, "wait is 1e+308 > 3600; a wait: a number in [0, 3600] s"),
    ("bad-huge-times.yaml", 32, 16, "timeout is 1e+308 > 3600; a timeout: a number in (0, 3600] s"),
    ("bad-name-characters.yaml", 15, 7, "name 'top.center' contains '.'"),
    ("bad-name-characters.yaml", 24, 15, "name 'wait' is the name of a phase parameter"),
    ("bad-unknown-key.yaml", 5, 5, "unknown key 'controled'; did you mean 'controlled'?"),
    ("bad-missing-key.yaml", 12, 5, "object 'target': missing required key 'geometry'"),
    ("bad-wrong-type.yaml", 20, 27, "max-trans-velocity is the text 'fast', not a number"),
    ("bad-min-above-max.yaml", 26, 17, "bounds has min 0.12 > max 0.1"),
    ("bad-undefined-object.yaml", 25, 83, "refers to undefined object 'table'"),
    ("bad-undefined-frame.yaml", 28, 51, "refers to undefined frame 'cup.rim'"),
    ("bad-undefined-parent-frame.yaml", 10, 26, "'from' names unknown frame 'bottom'"),
    ("bad-duplicate-phase.yaml", 33, 5, "duplicate phase name 'approach' (first at line 17)"),
    ("bad-duplicate-constraint.yaml", 27, 9, "duplicate constraint name 'cup-above-target'"),
    ("bad-duplicate-key.yaml", 33, 7, "duplicate key 'timeout'"),
    ("bad-non-finite.yaml", 21, 25, "min-rot-velocity is -inf, not a finite number"),
    ("bad-no-controlled-object.yaml", 4, 3, "no object is marked 'controlled: true'"),
    ("bad-velocity-excludes-zero.yaml", 35, 27, "min-trans-velocity is 0.05 > 0"),
    ("bad-bad-axis.yaml", 25, 108, "axis must be x, y, z or a 3-vector"),
    ("bad-stream-channel.yaml", 29, 26, "bounds stream is 5, not a text; a channel name"),
    ("bad-stream-channel.yaml", 45, 26, "bounds stream 'tilt height' is not a channel name"),
    (
        "bad-stream-initial.yaml",
        20,
        54,
        "max-trans-velocity initial is -0.5 < 0; a maximum translational velocity",
    ),
    ("bad-stream-initial.yaml", 29, 41, "bounds initial has min -0.03 > max -0.05"),
    ("bad-stream-key.yaml", 29, 32, "unknown key 'intial'; did you mean 'initial'?"),
    ("bad-stream-key.yaml", 32, 17, "bounds has both 'learn' and 'stream'"),
    ("bad-stream-key.yaml", 34, 25, "converged wait: missing required key 'stream'"),
]


@pytest.mark.parametrize(
    "name, line, column, message", BAD_FILES, ids=[f"{b[0]}:{b[1]}" for b in BAD_FILES]
)
def test_each_error_class_names_its_line(name, line, column, message):
    path = DATA / name
    with pytest.raises(MotionFrameError) as caught:
        load_motion_frame(path)
    expected = f"{path}:{line}:{column}: "
    located = [str(p) for p in caught.value.problems if str(p).startswith(expected)]
    assert any(message in text for text in located), str(caught.value)
    assert all(LOCATED.match(str(p)) for p in caught.value.problems)


MINIMAL = (DATA / "minimal.yaml").read_text().splitlines()
SYNTAX_EDITS = [  # (line, its new text, the line:col to report, message)
    (20, "     max-trans-velocity: 0.5", "20:6", "bad indentation of a mapping entry"),
    (20, "       max-trans-velocity: 0.5", "20:26", "unexpected ':'"),
    (27, "    - name: cup-upright", "27:5", "bad indentation of a list item"),
    # a first item sets its list's column: its mapping's next key is where the parser notices
    (40, "     - name: cup-above-target", "41:16", "unexpected ':'"),
    (
        17,
        "  - name approach",
        "17:5",
        "missing ':' after the key on this line (the parser noticed at 18:20)",
    ),
    (27, "      - name cup-upright", "27:9", "missing ':' after the key on this line"),
    (44, "      event leaving-ended", "44:7", "missing ':' after the key on this line"),
    (44, "      event leaving-ended\n\n      # why", "44:7", "noticed at 47:7"),
    (20, "      max-trans-velocity 0.5", "20:7", "missing ':' after the key that starts here"),
    (31, "      converged: {wait: 0.01, delta-v: 0.005", "31:45", "missing '}' to close the"),
    (2, "problem: 'place(cup, target)", "2:10", "the quoted text that starts here is not closed"),
    (20, "\tmax-trans-velocity: 0.5", "20:1", "a tab character"),
    (20, "      max-trans-velocity: 0.5\x07", "20:30", "character #x0007 is not allowed"),
]


@pytest.mark.parametrize("line, text, at, message", SYNTAX_EDITS)
def test_yaml_syntax_errors_name_the_line_to_fix(line, text, at, message, tmp_path):
    lines = list(MINIMAL)
    lines[line - 1] = text
    path = tmp_path / "frame.yaml"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    with pytest.raises(MotionFrameError) as caught:
        load_motion_frame(path)
    [problem] = caught.value.problems
    assert str(problem).startswith(f"{path}:{at}: "), str(problem)
    assert message in problem.what and LOCATED.match(str(problem))


def test_a_byte_that_is_not_utf8_is_located(tmp_path):
    path = tmp_path / "latin1.yaml"
    text = "\n".join(MINIMAL[:16] + ["  - name: appr\u00f6ach  # \u00e9"] + MINIMAL[17:])
    path.write_bytes(text.encode("latin-1"))
    with pytest.raises(MotionFrameError, match=r"latin1.yaml:17:15: byte 0xf6 is not UTF-8"):
        load_motion_frame(path)
    path.write_bytes(text.encode("utf-8").replace(b"\xc3\xa9", b"\xe9"))  # the 2nd only
    with pytest.raises(MotionFrameError, match=r"latin1.yaml:17:23: byte 0xe9 is not UTF-8"):
        load_motion_frame(path)


def test_every_problem_of_a_file_is_reported():
    with pytest.raises(MotionFrameError) as caught:
        load_motion_frame(DATA / "bad-several.yaml")
    lines = {p.line for p in caught.value.problems}
    assert {5, 26, 45} <= lines  # unknown key, min > max, negative timeout


def test_unreadable_and_empty_files_are_located_errors(tmp_path):
    empty = tmp_path / "empty.yaml"
    empty.write_text("")
    for path, message in ((tmp_path / "missing.yaml", "cannot read"), (empty, "empty")):
        with pytest.raises(MotionFrameError, match=message) as caught:
            load_motion_frame(path)
        assert LOCATED.match(str(caught.value))


def test_validate_command(capsys):
    assert main(["validate", str(POUR), str(DATA / "minimal.yaml")]) == 0
    out = capsys.readouterr().out.splitlines()
    assert len(out) == 2 and out[0].startswith(f"{POUR}: ok: pour(pancakemix, pancakemaker)")
    assert "42 parameters, 42 placeholders" in out[0]
    assert main(["validate", str(POUR), str(DATA / "bad-several.yaml")]) == 2
    captured = capsys.readouterr()
    errors = captured.err.splitlines()
    assert len(errors) >= 3 and all(LOCATED.match(e) for e in errors)
    assert captured.out.startswith(f"{POUR}: ok")


# -- random mutations never end in a traceback --------------------------------------------------
POUR_LINES = POUR.read_text().splitlines()
TOKENS = [
    "",
    " ",
    ":",
    "- ",
    "[",
    "]",
    "{",
    "}",
    "learn",
    "-1",
    "0.5",
    ".nan",
    "x",
    "true",
    "#",
    "name: q",
    "bounds: [1, 0]",
    "axis: w",
    "  ",
    "\t",
]


@st.composite
def mutated_pour(draw: st.DrawFn) -> str:
    lines = list(POUR_LINES)
    for _ in range(draw(st.integers(1, 3))):
        i = draw(st.integers(0, len(lines) - 1))
        kind = draw(st.sampled_from(["delete", "duplicate", "token", "indent", "swap", "char"]))
        if kind == "delete":
            del lines[i]
        elif kind == "duplicate":
            lines.insert(i, lines[i])
        elif kind == "token":
            cut = draw(st.integers(0, len(lines[i])))
            lines[i] = lines[i][:cut] + draw(st.sampled_from(TOKENS)) + lines[i][cut:]
        elif kind == "indent":
            lines[i] = draw(st.sampled_from(["", " ", "   "])) + lines[i].lstrip(" ")[:]
        elif kind == "swap":
            j = draw(st.integers(0, len(lines) - 1))
            lines[i], lines[j] = lines[j], lines[i]
        else:
            if lines[i]:
                cut = draw(st.integers(0, len(lines[i]) - 1))
                char = draw(st.characters(codec="ascii", exclude_categories=("Cc",)))
                lines[i] = lines[i][:cut] + char + lines[i][cut + 1 :]
        if not lines:
            lines = [""]
    return "\n".join(lines) + "\n"


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(mutated_pour())
def test_mutations_of_pour_load_or_fail_with_located_errors(text):
    try:
        frame = parse_motion_frame(text, "pour.yaml")
    except MotionFrameError as exc:
        assert exc.problems
        n_lines = max(1, text.count("\n") + 1)
        for problem in exc.problems:
            assert LOCATED.match(str(problem)), str(problem)
            assert 1 <= problem.line <= n_lines
    else:
        assert parse_motion_frame(dump_motion_frame(frame)) == frame


# -- binding ------------------------------------------------------------------------------------
def test_bind_fills_placeholders_and_reports_names():
    frame = load_motion_frame(DATA / "minimal.yaml")
    assert frame.placeholders == [
        "approach/cup-upright",
        "hold/min-rot-velocity",
        "hold/max-rot-velocity",
        "hold/cup-above-target",
    ]
    with pytest.raises(
        BindError,
        match=r"unbound placeholders: hold/min-rot-velocity, "
        r"hold/cup-above-target",
    ):
        frame.bind({}, use_defaults=True)
    with pytest.raises(BindError, match=r"no parameter named 'hold/nope'.*approach/cup-upright"):
        frame.bind({"hold/nope": (0, 1)})
    with pytest.raises(BindError, match=r"'hold/cup-above-target' has min 0.3 > max 0.1; a "):
        frame.bind({"hold/cup-above-target": (0.3, 0.1)})
    with pytest.raises(BindError, match="is nan, not a finite number"):
        frame.bind({"hold/min-rot-velocity": float("nan")})
    bound = frame.bind(
        {
            "hold/min-rot-velocity": -0.5,
            "hold/cup-above-target": (0.2, 0.21),
            "approach/cup-upright": [0.1, 0.108],
        },
        use_defaults=True,
    )
    assert bound.is_bound and bound != frame
    assert bound.parameters()["hold/max-rot-velocity"].value == 0.5  # the default
    assert bound.parameters()["approach/cup-upright"].value == (0.1, 0.108)
    assert bound.parameters()["approach/cup-above-target"].value == (0.10, 0.12)  # fixed
    assert frame.placeholders  # the original is unchanged


BAD_BOUNDS = [  # (parameter, value, what the message says)
    ("approach/wait", -0.1, "is -0.1 < 0; a wait: a number in [0, 3600] s"),
    ("approach/wait", True, "is True, not a number; a wait"),
    ("approach/wait", "1.5", "is the text '1.5', not a number; a wait"),
    ("approach/wait", 1e308, "is 1e+308 > 3600; a wait: a number in [0, 3600] s"),
    ("hold/min-rot-velocity", 0.5, "is 0.5 > 0; a minimum rotational velocity"),
    ("hold/max-rot-velocity", -1, "is -1 < 0; a maximum rotational velocity"),
    ("hold/max-trans-velocity", 1e308, "is 1e+308 > 10; a maximum translational velocity"),
    ("hold/max-rot-velocity", float("inf"), "is inf, not a finite number"),
    ("hold/cup-above-target", (0.1, 1e308), "has max that is 1e+308 > 10; a relative-position"),
    ("hold/cup-above-target", (False, 0.2), "has min that is False, not a number"),
    ("hold/cup-above-target", ("0.1", 0.2), "has min that is the text '0.1', not a number"),
    ("hold/cup-above-target", "0.1, 0.2", "is '0.1, 0.2', not a [min, max] pair"),
    ("hold/cup-above-target", 0.2, "is 0.2, not a [min, max] pair"),
]


@pytest.mark.parametrize("name, value, message", BAD_BOUNDS, ids=[repr(b[1]) for b in BAD_BOUNDS])
def test_bind_refuses_what_a_file_refuses(name, value, message):
    frame = load_motion_frame(DATA / "minimal.yaml")
    with pytest.raises(BoundValueError) as caught:
        frame.bind({name: value}, use_defaults=True)
    assert isinstance(caught.value, BindError) and isinstance(caught.value, CbmcError)
    text = str(caught.value)
    assert text.startswith(f"bound {name!r} {message}") and "\n" not in text, text


def test_bind_takes_numpy_numbers():
    frame = load_motion_frame(DATA / "minimal.yaml")
    bound = frame.bind(
        {
            "approach/wait": np.float32(0.5),
            "hold/min-rot-velocity": np.int64(-1),
            "hold/cup-above-target": np.array([0.1, 0.2]),
        },
        use_defaults=True,
    )
    params = bound.parameters()
    assert params["approach/wait"].value == 0.5 and params["hold/min-rot-velocity"].value == -1
    assert params["hold/cup-above-target"].value == (0.1, 0.2)
    assert all(type(v) is float for v in params["hold/cup-above-target"].value)


@pytest.mark.parametrize(
    "line, text, name, value",
    [
        (
            31,
            "      converged: {wait: -0.5, delta-v: 0.005, delta-omega: 0.02}",
            "approach/wait",
            -0.5,
        ),
        (
            31,
            "      converged: {wait: 1e308, delta-v: 0.005, delta-omega: 0.02}",
            "approach/wait",
            1e308,
        ),
        (20, "      max-trans-velocity: 11", "approach/max-trans-velocity", 11),
        (26, "        bounds: [0.12, 0.1]", "approach/cup-above-target", (0.12, 0.1)),
    ],
)
def test_file_and_bind_give_the_same_rule(line, text, name, value):
    """A value refused in a file is refused by ``bind`` with the same 'allowed' text."""
    lines = list(MINIMAL)
    lines[line - 1] = text
    with pytest.raises(MotionFrameError) as in_file:
        parse_motion_frame("\n".join(lines) + "\n", "f.yaml")
    with pytest.raises(BoundValueError) as in_bind:
        load_motion_frame(DATA / "minimal.yaml").bind({name: value}, use_defaults=True)
    [problem] = in_file.value.problems
    assert problem.line == line
    assert problem.allowed.startswith(in_bind.value.allowed)
    assert problem.what.endswith(in_bind.value.what.removeprefix(f"bound {name!r}"))


def test_load_bounds_checks_each_value_where_it_is(tmp_path, capsys):
    good = tmp_path / "good.yaml"
    good.write_text(
        "approach/wait: 0.5\nhold/cup-above-target: [0.1, 0.2]\nhold/min-rot-velocity: -1e-3\n"
    )
    assert load_bounds(good) == {
        "approach/wait": 0.5,
        "hold/cup-above-target": (0.1, 0.2),
        "hold/min-rot-velocity": -0.001,
    }
    cases = [
        (
            "b.json",
            '{\n  "approach/wait": 0.5,\n  "hold/wait": -1\n}',
            ":3:3: bound 'hold/wait' is -1 < 0",
        ),
        (
            "b.json",
            '{"hold/max-rot-velocity": true}',
            ":1:2: bound 'hold/max-rot-velocity' is True, not a",
        ),
        (
            "b.yaml",
            "approach/wait: 0.5\nhold/wait: '1.5'\n",
            ":2:1: bound 'hold/wait' is the text '1.5'",
        ),
        (
            "b.yaml",
            "hold/cup-above-target: [0, 1e308]\n",
            ":1:1: bound 'hold/cup-above-target' has max",
        ),
        ("b.yaml", "wait: 0.5\n", ":1:1: 'wait' is not a parameter name"),
        ("b.json", '{"hold/wait": 0.5,}', ":1:19: cannot read bounds"),
    ]
    for name, text, message in cases:
        path = tmp_path / name
        path.write_text(text)
        with pytest.raises(CbmcError) as caught:
            load_bounds(path)
        assert str(caught.value).startswith(f"{path}{message}"), str(caught.value)
        assert "\n" not in str(caught.value)
    # the CLI prints that one line and exits 2, before any plant is built
    path = tmp_path / "bad.json"
    path.write_text('{"hold/wait": -1}')
    assert main(["run", str(DATA / "minimal.yaml"), "--bounds", str(path)]) == 2
    err = capsys.readouterr().err.splitlines()
    assert err == [
        f"cbmc: error: {path}:1:2: bound 'hold/wait' is -1 < 0; a wait: a number in [0, 3600] s"
    ]


# -- the file's validator and schema.json agree ------------------------------------------------
GOOD_FILES = [
    POUR,
    *(
        DATA / name
        for name in (
            "minimal.yaml",
            "careful-pour.yaml",
            "fast-high-pour.yaml",
            "exponent-numbers.yaml",
            "streamed.yaml",
        )
    ),
]


def schema_errors(path: Path) -> list[str]:
    """What schema.json says of a file, read as editors (YAML 1.2) and cbmc read numbers."""
    jsonschema = pytest.importorskip("jsonschema")
    schema = json.loads((POUR.parent / "schema.json").read_text())
    try:
        data = yaml.load(path.read_bytes().decode("utf-8"), Loader=MotionFrameLoader)
    except (UnicodeDecodeError, yaml.YAMLError) as exc:
        return [f"unreadable: {exc}"]
    return [e.message for e in jsonschema.Draft202012Validator(schema).iter_errors(data)]


def validate_errors(path: Path) -> list[str]:
    try:
        load_motion_frame(path)
    except MotionFrameError as exc:
        return [str(p) for p in exc.problems]
    return []


@pytest.mark.parametrize("path", sorted(DATA.glob("*.yaml")) + [POUR], ids=lambda p: p.name)
def test_validate_refuses_whatever_the_schema_refuses(path):
    """Over the whole corpus: a file validate accepts, the schema accepts; so whatever the
    schema refuses, validate refuses (it may refuse more: references, min <= max)."""
    by_schema, by_validate = schema_errors(path), validate_errors(path)
    if not by_validate:
        assert not by_schema, by_schema
    if path in GOOD_FILES:
        assert not by_validate and not by_schema
    else:
        assert path.name.startswith("bad-") and by_validate


@pytest.mark.parametrize(
    "name",
    [
        "bad-quoted-number.yaml",
        "bad-huge-bound.yaml",
        "bad-huge-times.yaml",
        "bad-name-characters.yaml",
        "bad-wrong-type.yaml",
        "bad-stream-channel.yaml",
        "bad-stream-initial.yaml",
        "bad-stream-key.yaml",
    ],
)
def test_schema_refuses_quoted_numbers_and_huge_values(name):
    assert schema_errors(DATA / name) and validate_errors(DATA / name)


def test_numbers_are_yaml_numbers():
    """1e-3 (YAML 1.2) is a number, "0.5" is text; check_param is the one rule."""
    assert yaml.load("a: 1e-3", Loader=MotionFrameLoader) == {"a": 0.001}
    assert (
        load_motion_frame(DATA / "exponent-numbers.yaml").phases[0].end.converged.delta_v == 0.005
    )
    assert check_param("p/wait", 3600) == 3600.0 and check_param("p/c", [-10, 10]) == (-10.0, 10.0)
    for text in ('"0.5"', "0x1f", "1_000", "true", "~"):
        lines = list(MINIMAL)
        lines[19] = f"      max-trans-velocity: {text}"
        with pytest.raises(
            MotionFrameError, match=r"^f.yaml:20:27: phase 'approach' max-trans-velocity is "
        ):
            parse_motion_frame("\n".join(lines) + "\n", "f.yaml")


# -- compiling --------------------------------------------------------------------------------
def bound_pour():
    return load_motion_frame(POUR).bind({}, use_defaults=True)


def test_compile_needs_a_bound_frame_and_the_controlled_frame():
    cup = FloatingObject({"cup": (0, 0, 0)})
    with pytest.raises(BindError, match="unbound placeholders: move-above-pancakemaker/"):
        compile_motion_frame(load_motion_frame(POUR), cup, held=PAPER_CUP)
    with pytest.raises(ConfigurationError, match="no frame 'cup' for the controlled object"):
        compile_motion_frame(bound_pour(), FloatingObject(), held=PAPER_CUP)
    phases = compile_motion_frame(
        bound_pour(), FloatingObject(), controlled_frame="object", held=PAPER_CUP
    )
    assert [p.name for p in phases] == [p.name for p in bound_pour().phases]


GLASS_FRAME = Path(str(motionframes.directory() / "pour-glass.yaml"))


def _cup_height_seen(phases) -> float:
    """e3's z row (top centre above bottom centre) of phase 1 for an upright cup [m]."""
    controller = phases[0].controller
    q = configuration_from_pose(np.eye(3), np.zeros(3))
    controller.compute(Observation(q, {"glass": Pose(np.eye(3), np.array([0.3, 0.0, 0.0]))}))
    return float(controller.task_values[controller.rows("cup-top-above-bottom")][0])


def test_the_frame_takes_the_held_container_or_refuses_a_different_one():
    cup = FloatingObject({"cup": (0, 0, 0)})
    # pour.yaml is paper 002's cup: another container in the scene is refused, naming both
    with pytest.raises(
        ConfigurationError, match="is container 'paper002-cup', but the scene holds 'mug'"
    ):
        compile_motion_frame(bound_pour(), cup, held=held_container("mug"))
    # and it needs to know the height its top centre stands at
    with pytest.raises(ConfigurationError, match="takes its height from the container"):
        compile_motion_frame(bound_pour(), cup)
    # pour-glass.yaml takes whichever the scene holds: its top centre is that one's height
    glass = load_motion_frame(GLASS_FRAME).bind({}, use_defaults=True)
    for name in ("mug", "tall-cup", "wine-bottle"):
        held = held_container(name)
        phases = compile_motion_frame(glass, cup, held=held)
        assert _cup_height_seen(phases) == pytest.approx(held.height, abs=1e-12)
    # a literal cylinder must agree with the scene's container
    text = POUR.read_text().replace(
        "geometry: {container: paper002-cup}", "geometry: {cylinder: {radius: 0.05, height: 0.108}}"
    )
    literal = parse_motion_frame(text, "cyl.yaml").bind({}, use_defaults=True)
    assert compile_motion_frame(literal, cup, held=PAPER_CUP)  # the paper's cup: agrees
    assert compile_motion_frame(literal, cup)  # no scene: its own height
    with pytest.raises(
        ConfigurationError, match="cyl.yaml: object 'cup' is a cylinder of radius 0.05 m"
    ):
        compile_motion_frame(literal, cup, held=held_container("beaker"))


def test_cbmc_run_refuses_a_frame_for_another_container_before_any_work(capsys):
    code = main(["run", str(POUR), "--container", "beaker"])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1
    assert "but the scene holds 'beaker'; run it with --container paper002-cup" in err
    assert main(["run", str(POUR), "--container", "jug"]) == 2
    assert "unknown container 'jug'" in capsys.readouterr().err


def test_container_geometry_and_height_offsets_round_trip_and_bad_ones_are_located():
    frame = load_motion_frame(GLASS_FRAME)
    again = parse_motion_frame(dump_motion_frame(frame), "again.yaml")
    assert again.object("cup").geometry == frame.object("cup").geometry
    assert again.object("cup").frame("top-center").offset == (0.0, 0.0, "height")
    bad = GLASS_FRAME.read_text().replace("offset: [0.0, 0.0, height]", "offset: [0.0, 0.0, hight]")
    with pytest.raises(MotionFrameError, match=r"bad.yaml:\d+.*offset\[2\]"):
        parse_motion_frame(bad, "bad.yaml")


def test_compiled_rows_are_paper_002_task_functions():
    """Phase 1 rows are [e1; e3] and phase 2 rows [e2; e3] of eqs. 12-16, with the bounds and
    velocity limits of the file."""
    frame = bound_pour()
    cup = FloatingObject({"cup": (0, 0, 0)})
    phases = compile_motion_frame(frame, cup, held=PAPER_CUP)
    rng = np.random.default_rng(0)
    import pinocchio as pin

    q = configuration_from_pose(pin.exp3(rng.normal(size=3)), rng.uniform(-0.3, 0.3, 3))
    maker = Pose(np.eye(3), np.array([0.5, 0.1, 0.0]))
    state = KinematicState(cup)
    state.set(q, {"pancakemaker": maker})
    paper = PouringTasks.build("cup", "pancakemaker", cup_height=0.108)
    e1, e2, e3 = (
        paper.e1.evaluate(state)[0],
        paper.e2.evaluate(state)[0],
        paper.e3.evaluate(state)[0],
    )
    for phase, first in zip(phases, (e1, e2, e1), strict=True):
        controller = phase.controller
        controller.compute(Observation(q, {"pancakemaker": maker}))
        np.testing.assert_allclose(controller.task_values, np.concatenate([first, e3]), atol=1e-15)
        spec_rows = [c for c in phase.spec.constraints if c.controlled]
        assert [c.name for c in controller.constraints] == [c.name for c in spec_rows]
        for c, spec in zip(controller.constraints, spec_rows, strict=True):
            assert tuple(c.lower_array) + tuple(c.upper_array) == spec.bounds.value
        v = phase.spec.velocity
        np.testing.assert_array_equal(
            controller.limits.upper_array,
            [v["max-trans-velocity"].value] * 3 + [v["max-rot-velocity"].value] * 3,
        )


# -- streamed bounds --------------------------------------------------------------------------
STREAMED = DATA / "streamed.yaml"


def test_streamed_placeholders_load_and_tell_themselves_apart():
    frame = load_motion_frame(STREAMED)
    params = frame.parameters()
    assert frame.streamed == {
        "approach/max-trans-velocity": "monitor",
        "approach/cup-tilt": "tilt",
        "approach/wait": "monitor",
        "hold/cup-above-target": "tilt.height",
    }
    assert params["approach/cup-tilt"] == Param((-0.05, -0.03), stream="tilt")
    assert params["approach/cup-tilt"].streamed and params["approach/cup-tilt"].bound
    assert params["approach/wait"].value == 0.01
    assert params["approach/max-trans-velocity"].value == 0.5
    # without an initial value a streamed bound is a placeholder; static ones are not streamed
    assert params["hold/cup-above-target"] == Param(None, learn=True, stream="tilt.height")
    assert frame.placeholders == [
        "approach/cup-upright",
        "hold/min-rot-velocity",
        "hold/max-rot-velocity",
        "hold/cup-above-target",
    ]
    assert not params["approach/cup-upright"].streamed and params["approach/cup-upright"].learn
    assert not params["approach/cup-above-target"].streamed
    assert main(["validate", str(STREAMED)]) == 0


def test_streamed_placeholders_bind_and_compile():
    frame = load_motion_frame(STREAMED)
    with pytest.raises(
        BindError,
        match=r"unbound placeholders: hold/min-rot-velocity, hold/cup-above-target .*; "
        r"streamed ones \(hold/cup-above-target\) start from a bound value or their 'initial'",
    ):
        frame.bind({}, use_defaults=True)  # a streamed bound without initial has no default
    with pytest.raises(BindError, match="unbound placeholders: .*hold/cup-above-target"):
        compile_motion_frame(frame, FloatingObject({"cup": (0, 0, 0)}), held=PAPER_CUP)
    with pytest.raises(BoundValueError, match=r"bound 'approach/cup-tilt' has min 0.1 > max 0"):
        frame.bind({"approach/cup-tilt": (0.1, 0.0)}, use_defaults=True)  # the one rule
    bound = frame.bind(
        {
            "hold/min-rot-velocity": -0.5,
            "hold/cup-above-target": (0.10, 0.12),  # its start value
            "approach/max-trans-velocity": 0.4,  # overrides the initial 0.5
        },
        use_defaults=True,
    )
    params = bound.parameters()
    assert bound.is_bound and bound.streamed == frame.streamed  # still streamed
    assert params["hold/cup-above-target"] == Param((0.10, 0.12), stream="tilt.height")
    assert params["approach/max-trans-velocity"] == Param(0.4, stream="monitor")
    assert params["approach/cup-tilt"].value == (-0.05, -0.03)  # the initial value
    assert parse_motion_frame(dump_motion_frame(bound)) == bound
    phases = compile_motion_frame(bound, FloatingObject({"cup": (0, 0, 0)}), held=PAPER_CUP)
    approach, hold = (p.controller for p in phases)
    tilt = approach.rows("cup-tilt")
    assert (approach.lower_bounds[tilt][0], approach.upper_bounds[tilt][0]) == (-0.05, -0.03)
    assert approach.velocity_bounds[1].tolist() == [0.4, 0.4, 0.4, 1.0, 1.0, 1.0]
    assert hold.lower_bounds[hold.rows("cup-above-target")][0] == 0.10


def test_a_frame_whose_streamed_bounds_all_have_initial_values_compiles_as_it_is():
    text = STREAMED.read_text(encoding="utf-8").replace(
        "bounds: {stream: tilt.height}", "bounds: {stream: tilt.height, initial: [0.1, 0.12]}"
    )
    frame = parse_motion_frame(text, "f.yaml").bind({"hold/min-rot-velocity": -0.5}, True)
    phases = compile_motion_frame(frame, FloatingObject({"cup": (0, 0, 0)}), held=PAPER_CUP)
    assert [p.name for p in phases] == ["approach", "hold"]


@pytest.mark.parametrize(
    "text, message",
    [
        ("{stream: tilt}", None),
        ("{stream: '5'}", None),  # a text: a channel may start with a digit
        ("{stream: tilt, initial: [0.1, 0.2]}", None),
        (
            "{stream: }",  # an empty value: located just after its key's ':'
            "f.yaml:26:25: phase 'approach' constraint 'cup-above-target' bounds "
            "stream is empty, not a text; a channel name such as 'tilt' (letters, digits, "
            "'_', '.', '-')",
        ),
        (
            "{stream: [a]}",
            "f.yaml:26:26: phase 'approach' constraint 'cup-above-target' bounds "
            "stream must be a channel name; a channel name such as 'tilt'",
        ),
        (
            "{stream: -tilt}",
            "f.yaml:26:26: phase 'approach' constraint 'cup-above-target' bounds "
            "stream '-tilt' is not a channel name; a channel name such as 'tilt'",
        ),
        (
            "{stream: tilt, initial: 0.1}",
            "f.yaml:26:41: phase 'approach' constraint "
            "'cup-above-target' bounds initial must be a [min, max] pair; a relative-position "
            "bound",
        ),
        (
            "{stream: tilt, initial: [0, 1e308]}",
            "f.yaml:26:45: phase 'approach' constraint "
            "'cup-above-target' bounds initial max is 1e+308 > 10; a relative-position bound",
        ),
        (
            "{}",
            "f.yaml:26:17: phase 'approach' constraint 'cup-above-target' bounds: missing "
            "required key 'learn' or 'stream'; {learn: [-0.01, 0.01]} or {stream: <channel>, "
            "initial: [-0.01, 0.01]}",
        ),
        (
            "{learn: [0, 1], initial: [0, 1]}",
            "f.yaml:26:42: phase 'approach' constraint "
            "'cup-above-target' bounds: 'initial' belongs to a streamed bound; {stream: <channel>, "
            "initial: [-0.01, 0.01]}; a placeholder's default is {learn: [-0.01, 0.01]}",
        ),
        (
            "{stream: a, stream: b}",
            "f.yaml:26:29: phase 'approach' constraint 'cup-above-target' "
            "bounds: duplicate key 'stream'; each key once",
        ),
    ],
)
def test_stream_placeholders_are_validated_with_located_one_line_errors(text, message):
    """Each form, at minimal.yaml's line 26 (``bounds:`` of approach/cup-above-target);
    the schema agrees on what the validator accepts."""
    lines = list(MINIMAL)
    lines[25] = f"        bounds: {text}"
    source = "\n".join(lines) + "\n"
    if message is None:
        frame = parse_motion_frame(source, "f.yaml")
        assert frame.parameters()["approach/cup-above-target"].streamed
        jsonschema = pytest.importorskip("jsonschema")
        schema = json.loads((POUR.parent / "schema.json").read_text())
        jsonschema.validate(yaml.load(source, Loader=MotionFrameLoader), schema)
        return
    with pytest.raises(MotionFrameError) as caught:
        parse_motion_frame(source, "f.yaml")
    [problem] = caught.value.problems
    assert str(problem).startswith(message), str(problem)
    assert LOCATED.match(str(problem)) and "\n" not in str(problem)


def test_each_bad_stream_file_gives_exactly_its_problems():
    expected = {
        "bad-stream-channel.yaml": [(29, 26), (45, 26)],
        "bad-stream-initial.yaml": [(20, 54), (29, 41)],
        "bad-stream-key.yaml": [(29, 32), (32, 17), (34, 25)],
    }
    for name, places in expected.items():
        with pytest.raises(MotionFrameError) as caught:
            load_motion_frame(DATA / name)
        assert [(p.line, p.column) for p in caught.value.problems] == places, str(caught.value)
