"""The command line: help on every command, and one-line errors (exit 2) for bad input."""

import contextlib
import csv
import io
import json
import os
import warnings

import pytest

from qp_servo.cli.args import UsageError
from qp_servo.cli.main import build_parser, held_warnings, main
from qp_servo.exceptions import SceneError
from qp_servo.laws.qp.settings import QPSettings
from qp_servo.metrics import METRIC_KEYS
from qp_servo.scene import load_scene, scenes_dir

COMMANDS = ["list", "demo", "run", "compare"]


@pytest.mark.parametrize("command", COMMANDS)
def test_help_on_every_command(command, capsys):
    with pytest.raises(SystemExit) as exit_info:
        main([command, "--help"])
    assert exit_info.value.code == 0
    assert "usage: qp-servo" in capsys.readouterr().out


BAD = [
    # (arguments, a fragment of the one-line message)
    (["run", "--controller", "nope"], "unknown controller 'nope'"),
    (["run", "--controller", "qp", "--descriptor", "square"], "unknown descriptor"),
    (["run", "--controller", "qp", "--trajectory", "sqaure"], "unknown trajectory"),
    (["run", "--controller", "qp", "--trajectory", "circle:radius=-1"], "radius"),
    (["run", "--controller", "qp", "--trajectory", "circle:radius"], "circle"),
    (["run", "--controller", "qp", "--scenario", "nothere"], "unknown scenario"),
    (["run", "--controller", "qp", "--duration", "0"], "--duration must be > 0"),
    (["run", "--controller", "qp", "--duration", "ten"], "--duration must be a number"),
    (["run", "--controller", "qp", "--rate", "-5"], "--rate must be > 0"),
    (["run", "--controller", "qp", "--gain", "0"], "--gain must be > 0"),
    (["run", "--controller", "qp", "--gain", "nan"], "--gain must be finite"),
    (["run", "--controller", "qp", "--pixel-noise", "-1"], "--pixel-noise must be >= 0"),
    (["run", "--controller", "qp", "--drop-frames", "1.5"], "--drop-frames must be < 1"),
    (["run", "--controller", "qp", "--latency-steps", "x"], "whole number"),
    (
        ["run", "--controller", "qp", "--q0", "0,1,2"],
        "q0 has 3 values but scene sphere_tracking controls 6",
    ),
    (["run", "--controller", "qp", "--q0", "0,1,2,a,4,5"], "must be numbers"),
    (["run", "--controller", "qp", "--solver", "foo"], "unknown or uninstalled solver"),
    (["run", "--controller", "qp", "--metrics-json", "/nonexistent/m.json"], "does not exist"),
    (["compare", "--out", "/proc/forbidden"], "cannot create output directory"),
    (["compare", "--out", "x", "--controllers", "qp,qp"], "twice"),
    (["run", "--controller", "qp", "--rrd", "/nonexistent/run.rrd"], "/nonexistent"),
    (["run", "--controller", "qp", "--connect", "rerun+http://127.0.0.1:9/proxy"], "127.0.0.1"),
    (["run", "--controller", "qp", "--image-every", "0"], "--image-every must be >= 1"),
    (["run", "--controller", "qp", "--width", "wide"], "--width must be a whole number"),
    (["run", "--controller", "qp", "--width", "40000"], "width must be at most 4096"),
    (["compare", "--out", "x", "--solver", "nope"], "unknown or uninstalled solver"),
    (["compare", "--out", "x", "--controllers", "qp,zz"], "unknown controller 'zz'"),
    (["compare", "--out", "x", "--jobs", "0"], "--jobs must be >= 1"),
    (["compare", "--out", "x", "--pixel-noise", "loud"], "--pixel-noise must be a number"),
    (["compare", "--out", "x", "--trajectory", "line:amplitude=big"], "amplitude"),
    (["demo", "--descriptor", "blob"], "unknown descriptor"),
    (
        ["run", "--controller", "qp", "--law-option", "smoothnes=3"],
        "smoothnes: qp has no such option; did you mean 'smoothness'?",
    ),
    (
        ["run", "--controller", "qp", "--law-option", "smoothness=abc"],
        "smoothness: expected a finite number >= 0, got 'abc'",
    ),
    (["run", "--controller", "qp", "--law-option", "feedforward=maybe"], "expected a boolean"),
    (["run", "--controller", "qp-triangel"], "did you mean 'qp-triangle'?"),
    (["run", "--controller", "qp", "--scenario", "circel"], "did you mean 'circle'?"),
    (["run", "--controller", "qp", "--descriptor", "spere"], "did you mean 'sphere'?"),
    (["run", "--controller", "qp", "--trajectory", "circle:perod=3"], "unknown key 'perod'"),
    (["run", "--controller", "paper-a", "--solver", "daqp"], "--solver applies to QP"),
    (["run", "--controller", "paper-b", "--no-feedforward"], "--no-feedforward applies to QP"),
    (["run", "--controller", "qp", "--law-option", "damping"], "needs KEY=VALUE"),
    (
        ["run", "--controller", "paper-c", "--law-option", "reading=wrong"],
        "reading: expected one of design, literal, got 'wrong'",
    ),
    (
        ["run", "--controller", "qp", "--law-option", "damping=-1"],
        "damping: expected a finite number >= 0",
    ),
    (["run", "--controller", "qp", "--q0", "5,0.785,-3.14,0,0.785,0"], "outside its range"),
    (["run", "--controller", "qp", "--q0", "1e308,0,0,0,0,0"], "not a finite number of at most"),
    (["run", "--controller", "qp", "--fovy", "179.9"], "fovy_deg must be in [2, 150]"),
    (["run", "--controller", "qp", "--scene", "nope.xml"], "scene file not found"),
    (["run", "--controller", "qp", "--scene", "./nope.xml"], "scene file not found"),
    (["run", "--controller", "qp", "--controllers", "qp,,paper-a"], "unrecognized"),
    (["compare", "--out", "x", "--controllers", "qp,,paper-a"], "empty name"),
    (["run", "--controller", "qp", "--gain", "100"], "lambda T = 2 >= 2"),
    (["run", "--controller", "qp", "--law-option", "limit_margin=-0.5"], "limit_margin"),
    (["run", "--controller", "qp", "--law-option", "limit_margin=10"], "leaves no room"),
    (["run", "--controller", "qp", "--law-option", "acceleration_limit=0"], "> 0 or none"),
    (["run", "--controller", "qp", "--law-option", "visibility_margin_px=-10"], ">= 0"),
    (["run", "--controller", "qp", "--metrics-json", "/sys/m.json"], "cannot write"),
    (["run"], "--controller"),
    (["run", "--controller", "qp", "--duration", "1e308"], "duration_s must be at most 3600 s"),
    (["run", "--controller", "qp", "--duration", "1e12"], "duration_s must be at most 3600 s"),
    (["run", "--controller", "qp", "--rate", "1e308"], "rate_hz must be in [1, 1000] Hz"),
    (["compare", "--out", "x", "--duration", "1e308"], "duration_s must be at most 3600 s"),
    (["compare", "--out", "x", "--rate", "1e308"], "rate_hz must be in [1, 1000] Hz"),
    (["frobnicate"], "invalid choice"),
]


@pytest.mark.parametrize(("argv", "fragment"), BAD)
def test_bad_input_is_one_line_and_exit_2(argv, fragment, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("qp-servo: error: ")
    assert err.count("\n") == 1, err
    assert fragment in err
    assert "Traceback" not in err


@pytest.mark.parametrize(
    "text",
    [
        "duration_s = = 3\n",  # Malformed TOML.
        "duration_s = -3\n",
        "rate_hz = 'fast'\n",
        "q0 = [0.0, 1.0]\n",
        "colour = 'red'\n",  # Unknown key.
        "trajectory = 'circle:radius=0'\n",
    ],
)
def test_bad_scenario_file_is_one_line(tmp_path, capsys, text):
    bad = tmp_path / "bad.toml"
    bad.write_text(text)
    assert main(["run", "--controller", "qp", "--scenario", str(bad)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("qp-servo: error: ") and err.count("\n") == 1, err


def test_unreadable_scenario_file_is_one_line(tmp_path, capsys):
    assert main(["run", "--controller", "qp", "--scenario", str(tmp_path / "none.toml")]) == 2
    assert capsys.readouterr().err.count("\n") == 1


def test_run_writes_metrics_json(tmp_path, capsys):
    out = tmp_path / "m.json"
    code = main(
        [
            "run",
            "--controller",
            "paper-a",
            "--scenario",
            "static",
            "--duration",
            "0.4",
            "--kinematic",
            "--quiet",
            "--metrics-json",
            str(out),
        ]
    )
    assert code == 0
    metrics = json.loads(out.read_text())
    assert list(metrics)[: len(METRIC_KEYS)] == list(METRIC_KEYS)  # The one list, in order.
    assert metrics["steps"] == 20 and metrics["controller"] == "paper-a"
    table = capsys.readouterr().out.split("metrics written")[0]
    assert "paper-a" in table and max(len(line) for line in table.splitlines()) <= 100


def test_list_names_solvers_and_presets(capsys):
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    for word in ("daqp", "paper-c", "qp-triangle", "sphere", "circle", "figure8"):
        assert word in out


@pytest.mark.parametrize("word", ["no", "off", "0", "false", "No"])
def test_boolean_law_option_words_parse_as_false(word):
    """``feedforward=no`` (off, 0, false, any case) is the boolean False, not a string."""
    assert QPSettings.parse_text([("feedforward", word)]) == {"feedforward": False}


@pytest.mark.slow
def test_a_boolean_law_option_switches_the_run(tmp_path):
    """``--law-option feedforward=off`` is the same run as ``--no-feedforward``, and not
    the run with it on."""
    base = ["run", "--controller", "qp", "--duration", "1", "--kinematic", "--quiet"]
    runs = {}
    for name, extra in (
        ("word", ["--law-option", "feedforward=off"]),
        ("flag", ["--no-feedforward"]),
        ("on", ["--law-option", "feedforward=yes"]),
    ):
        path = tmp_path / f"{name}.json"
        assert main([*base, *extra, "--metrics-json", str(path)]) == 0
        runs[name] = json.loads(path.read_text())
    key = "center_error_px_steady"
    assert runs["word"][key] == runs["flag"][key] != runs["on"][key]


@pytest.mark.slow
def test_compare_into_an_old_folder_leaves_no_stale_recording(tmp_path):
    stale = tmp_path / "comparison.rrd"
    stale.write_bytes(b"an older comparison")
    argv = ["compare", "--out", str(tmp_path), "--controllers", "paper-a", "--no-rrd"]
    assert main([*argv, "--duration", "0.2", "--kinematic", "--quiet"]) == 0
    assert not stale.exists()
    assert (tmp_path / "metrics.json").is_file() and (tmp_path / "comparison.png").is_file()


def test_list_shows_option_types_and_defaults(capsys):
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    assert "feedforward: bool = true" in out and "smoothness: float = 400 >= 0" in out
    assert "visibility_margin_px: float | none = 20 >= 0" in out


def test_help_shows_defaults(capsys):
    with pytest.raises(SystemExit):
        main(["run", "--help"])
    out = capsys.readouterr().out
    assert "(default: circle)" in out and "(default: eye)" in out and "(default: text)" in out


@pytest.mark.slow
@pytest.mark.parametrize("fmt", ["markdown", "csv", "json"])
def test_table_formats(fmt, capsys):
    argv = ["run", "--controller", "paper-a", "--duration", "0.2", "--kinematic", "--quiet"]
    assert main([*argv, "--format", fmt]) == 0
    out = capsys.readouterr().out
    first = out.lstrip().splitlines()[0]
    assert {"markdown": first.startswith("|"), "csv": "," in first, "json": first[0] in "[{"}[fmt]


@pytest.mark.parametrize("command", ["run", "compare", "live"])
def test_image_every_help_states_the_file_cap_and_a_given_n_is_passed_on(command, capsys):
    """The default is every step to a viewer, at most FILE_IMAGE_RATE_HZ images per
    simulated second to a file; no ``--image-every`` is None (the library's default),
    a given N is passed on as given (the library obeys it)."""
    from qp_servo.cli.main import build_parser
    from qp_servo.recording import FILE_IMAGE_RATE_HZ

    with pytest.raises(SystemExit):
        main([command, "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert f"at most {FILE_IMAGE_RATE_HZ:g} images per simulated second" in text
    assert "every N steps (default: 1)" not in text
    required = {
        "run": ["--controller", "qp"],
        "compare": ["--out", "o"],
        "live": ["--controller", "qp", "--driver", "sim", "--scene", "panda_sphere"],
    }
    parser = build_parser()
    assert parser.parse_args([command, *required[command]]).image_every is None
    given = parser.parse_args([command, *required[command], "--image-every", "1"])
    assert given.image_every == 1


@pytest.mark.slow  # Spawned workers, as the other compare test here.
def test_compare_counts_the_steps_of_its_runs(tmp_path, capsys):
    """The progress counts steps within the runs (two runs of 10 steps: 0/20 at the
    start, 20/20 at the end), with the runs done as its note."""
    argv = ["compare", "--out", str(tmp_path), "--controllers", "paper-a,paper-b", "--no-rrd"]
    assert main([*argv, "--duration", "0.2", "--kinematic", "--jobs", "1"]) == 0
    lines = [line for line in capsys.readouterr().err.splitlines() if line.startswith("[")]
    assert "0/20 steps" in lines[0]
    assert "20/20 steps" in lines[-1] and lines[-1].endswith("2/2 controllers done")


def test_list_fits_the_text_width_and_keeps_every_word(capsys):
    """``qp-servo list`` wraps its long lines (a scenario list, preset descriptions,
    setting helps) within the text width, and every name and description is there."""
    from qp_servo.laws.presets import LAWS, PRESETS
    from qp_servo.outputs.table import TEXT_WIDTH
    from qp_servo.scenario import available_scenarios

    assert main(["list"]) == 0
    out = capsys.readouterr().out
    assert max(len(line) for line in out.splitlines()) <= TEXT_WIDTH
    flat = " ".join(out.split())
    for name in available_scenarios():
        assert f" {name}," in flat or f" {name} " in flat or flat.endswith(name), name
    for preset in PRESETS.values():
        assert " ".join(preset.description.split()) in flat, preset.name
    for cls in LAWS.values():
        for spec in cls.SETTINGS.specs():
            assert " ".join(spec.describe().split()) in flat, spec.name


def test_a_refused_compare_leaves_no_out_folder(tmp_path, capsys):
    out = tmp_path / "cmp"
    assert main(["compare", "--out", str(out), "--duration", "1e308"]) == 2
    assert capsys.readouterr().err.count("\n") == 1
    assert not out.exists()


@pytest.mark.parametrize("command", ["run", "compare", "calibrate"])
def test_a_negative_leading_list_is_a_value_after_a_space(command):
    """``--distortion -0.18,0.05,0,0`` (barrel distortion, k1 < 0) and ``--q0 -0.5,...``
    take the list as the option's value, as the ``=`` form does; an unknown option is
    still refused."""
    head = {"run": ["run", "--controller", "qp"], "compare": ["compare", "--out", "x"]}
    head["calibrate"] = ["calibrate", "collect", "--views", "3", "--out", "x"]
    args = build_parser().parse_args([*head[command], "--distortion", "-0.18,0.05,0,0"])
    assert args.distortion == (-0.18, 0.05, 0.0, 0.0)
    if command != "calibrate":
        args = build_parser().parse_args([*head[command], "--q0", "-0.5,1e-3,-2,0,0,0"])
        assert args.q0 == (-0.5, 1e-3, -2.0, 0.0, 0.0, 0.0)
    with pytest.raises(UsageError, match="unrecognized arguments: -x"):
        build_parser().parse_args([*head[command], "-x"])


def test_the_distortion_help_gives_no_equals_form_advice(capsys):
    with pytest.raises(SystemExit):
        main(["run", "--help"])
    assert "= form" not in capsys.readouterr().out


def _parsed(fmt: str, out: str):
    """stdout of ``--format json|csv`` parsed whole: a JSON document, or CSV rows all as
    wide as the header."""
    if fmt == "json":
        return json.loads(out)
    rows = list(csv.reader(io.StringIO(out)))
    assert rows and all(len(row) == len(rows[0]) for row in rows), out
    return [dict(zip(rows[0], row, strict=True)) for row in rows[1:]]


@pytest.mark.parametrize("fmt", ["json", "csv"])
def test_run_stdout_is_the_table_alone_in_json_and_csv(fmt, tmp_path, capsys):
    """With a recording and a metrics file, their "written to" lines go to stderr."""
    argv = ["run", "--controller", "paper-a", "--scenario", "static", "--duration", "0.2"]
    argv += ["--kinematic", "--vision", "exact", "--quiet", "--format", fmt]
    argv += ["--rrd", str(tmp_path / "r.rrd"), "--metrics-json", str(tmp_path / "m.json")]
    assert main(argv) == 0
    captured = capsys.readouterr()
    rows = _parsed(fmt, captured.out)
    assert [r["controller"] for r in rows] == ["paper-a"]
    assert "recording written to" in captured.err and "metrics written to" in captured.err


@pytest.mark.slow
@pytest.mark.parametrize("fmt", ["json", "csv"])
def test_compare_stdout_is_the_table_alone_in_json_and_csv(fmt, tmp_path, capsys):
    """The "wrote ..." line goes to stderr."""
    argv = ["compare", "--out", str(tmp_path), "--controllers", "paper-a,paper-b", "--quiet"]
    argv += ["--scenario", "static", "--duration", "0.2", "--kinematic", "--vision", "exact"]
    assert main([*argv, "--jobs", "1", "--format", fmt]) == 0
    captured = capsys.readouterr()
    rows = _parsed(fmt, captured.out)
    assert [r["controller"] for r in rows] == ["paper-a", "paper-b"]
    assert f"wrote {tmp_path / 'metrics.json'}" in captured.err


def _latin1_scene(folder):
    """sphere_tracking with its first link's body named in Latin-1 (b'li\\xe9n1')."""
    for name in ("sphere_tracking.xml", "sphere_world.xml"):
        (folder / name).write_bytes((scenes_dir() / name).read_bytes())
    arm = (scenes_dir() / "puma560.xml").read_bytes()
    assert b'body name="link1"' in arm
    (folder / "puma560.xml").write_bytes(arm.replace(b'body name="link1"', b'body name="li\xe9n1"'))
    return folder / "sphere_tracking.xml"


def test_a_scene_with_a_non_utf8_name_is_refused_with_one_line(tmp_path, capsys):
    """A Latin-1 body name: refused when the scene is read (naming the name and the file),
    before a recording is opened: no traceback, no .rrd left behind."""
    scene, rrd = _latin1_scene(tmp_path), tmp_path / "run.rrd"
    with pytest.raises(SceneError, match=r"name 'li\\xe9n1' is not UTF-8"):
        load_scene(scene)
    argv = ["run", "--controller", "qp", "--scene", str(scene), "--duration", "0.1", "--quiet"]
    assert main([*argv, "--rrd", str(rrd)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("qp-servo: error: ") and err.count("\n") == 1, err
    assert "is not UTF-8" in err and "sphere_tracking.xml" in err
    assert not rrd.exists()


def test_a_refused_command_prints_no_warning_before_its_error_line(capsys):
    """A radius of 1e308 overflows in the in-view check (numpy's RuntimeWarnings), which
    then refuses the run: the error line alone reaches the user."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        code = main(["run", "--controller", "qp", "--trajectory", "circle:radius=1e308"])
    assert code == 2
    err = capsys.readouterr().err
    assert err.startswith("qp-servo: error: ") and err.count("\n") == 1, err
    assert [str(w.message) for w in caught] == []


@pytest.mark.parametrize(
    ("raised", "shown"), [(None, True), (SceneError("refused"), False), (ValueError("bug"), True)]
)
def test_held_warnings_show_after_the_block_unless_it_is_refused(raised, shown):
    """Held, then shown once the block ends (a bug's exception too); dropped when it
    ends on a named error (its one line says it all)."""
    with warnings.catch_warnings(record=True) as outer:
        warnings.simplefilter("always")
        with contextlib.suppress(Exception), held_warnings():
            warnings.warn("overflow", RuntimeWarning, stacklevel=1)
            during = list(outer)
            if raised is not None:
                raise raised
    assert during == []  # Held while the block runs.
    assert [str(w.message) for w in outer] == (["overflow"] if shown else [])


def test_a_scene_path_that_is_not_utf8_is_refused_with_one_line(tmp_path, capsys):
    """A file name with a Latin-1 byte (b'caf\\xe9.xml'): MuJoCo takes UTF-8 paths only."""
    scene = tmp_path / os.fsdecode(b"caf\xe9.xml")
    scene.write_bytes((scenes_dir() / "sphere_tracking.xml").read_bytes())
    assert main(["run", "--controller", "qp", "--scene", str(scene), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("qp-servo: error: ") and err.count("\n") == 1, err
    assert "caf\\xe9.xml" in err and "not UTF-8" in err
