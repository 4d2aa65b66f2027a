"""Sweep specs: validation before any run (exit 2, one line) and expansion into cells."""

from __future__ import annotations

import textwrap

import pytest

from qp_servo.cli import sweep as command
from qp_servo.sweep import InvalidSweep, engine, load_spec, parse_spec, run_sweep

BASE = """\
controllers = ["paper-c", "qp"]
scenarios = ["circle"]
seeds = 2
[set]
duration_s = 0.5
kinematic = true
"""
QP_ONLY = BASE.replace('"paper-c", ', "")


def _write(tmp_path, text: str):
    path = tmp_path / "spec.toml"
    path.write_text(textwrap.dedent(text))
    return path


def _fail(tmp_path, capsys, text: str, *extra: str) -> str:
    path = _write(tmp_path, text)
    code = command.main([str(path), "--out", str(tmp_path / "out"), *extra])
    err = capsys.readouterr().err
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("qp-servo: error: ")
    assert not (tmp_path / "out").exists()  # Nothing ran, nothing was created.
    return lines[0]


def test_cells_expand_in_order(tmp_path):
    spec = load_spec(
        _write(
            tmp_path,
            BASE + '[grid]\npixel_noise_px = [0.0, 0.5, 1.0]\n"law.interaction" = ["current"]\n',
        )
    )
    cells = spec.cells()
    assert len(cells) == 2 * 3 * 2
    first = cells[0]
    assert first.labels() == {
        "controller": "paper-c",
        "scenario": "circle",
        "seed": 0,
        "pixel_noise_px": 0.0,
        "law.interaction": "current",
    }
    assert first.scenario_obj.duration_s == 0.5 and first.scenario_obj.kinematic
    assert first.controller_spec.options == (("interaction", "current"),)
    assert [c.seed for c in cells[:4]] == [0, 1, 0, 1]
    assert cells[2].scenario_obj.pixel_noise_px == 0.5
    assert len({c.cell_id for c in cells}) == len(cells)
    assert [c.index for c in cells] == list(range(len(cells)))


def test_seed_list_and_scenario_path(tmp_path):
    (tmp_path / "mine.toml").write_text('trajectory = "static"\nduration_s = 1.0\n')
    spec = parse_spec(
        {"controllers": ["qp"], "scenarios": ["mine.toml"], "seeds": [3, 7]}, base_dir=tmp_path
    )
    assert [(c.scenario, c.seed, c.scenario_obj.seed) for c in spec.cells()] == [
        ("mine", 3, 3),
        ("mine", 7, 7),
    ]


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        (BASE + "colour = 1\n", "unknown key 'colour'"),
        (BASE + "[grid]\nnoise = [0.0]\n", "[grid] unknown key 'noise'"),
        (BASE.replace('"qp"]', '"qq"]'), "unknown controller 'qq'"),
        (BASE + '[grid]\n"law.smoothness" = [1.0]\n', "paper-c has no such option"),
        (
            QP_ONLY + '[grid]\n"law.smoothness" = ["abc", 100.0]\n',
            "[grid] law.smoothness = 'abc', controller qp: --law-option smoothness: expected a "
            "finite number >= 0",
        ),
        (QP_ONLY + '[grid]\n"law.damping" = [1.0, -1.0]\n', "law.damping = -1.0"),
        (QP_ONLY.replace("[set]", '[set]\n"law.feedforward" = "maybe"'), "[set], controller qp"),
        (BASE + "[grid]\npixel_noise_px = []\n", "empty list"),
        (BASE.replace('["circle"]', "[]"), "scenarios is an empty list"),
        (BASE.replace('["circle"]', '["nowhere"]'), "unknown scenario 'nowhere'"),
        (BASE.replace("seeds = 2", "seeds = 0"), "seeds must be >= 1"),
        (BASE + "[grid]\npixel_noise_px = [-1.0]\n", "pixel_noise_px must be >= 0"),
        (BASE + "[grid]\nduration_s = [1.0]\n", "both in [set] and in [grid]"),
        (BASE + "[grid]\nlatency_steps = 2\n", "must be a list"),
        ("controllers = [\n", "cannot parse sweep spec"),
        (BASE.replace("seeds = 2", "seeds = 200000"), "400000 cells, more than 100000"),
        (
            BASE.replace('["paper-c", "qp"]', '["pbvs", "qp"]'),
            "controller pbvs (descriptor pose) cannot run scenario circle: its target is a sphere",
        ),
        (BASE + "[grid]\ntrajectory = ['static', 'circel']\n", "[grid] trajectory = 'circel'"),
        (
            QP_ONLY.replace("[set]", '[set]\nscene = "marker_tracking"'),
            "controller qp (descriptor sphere) cannot run scene marker_tracking: its target is "
            "a marker",
        ),
        (QP_ONLY + '[grid]\ntarget = ["sphere", "marker"]\n', "its target is a marker"),
    ],
)
def test_bad_spec_is_one_line_exit_2(tmp_path, capsys, text, needle):
    line = _fail(tmp_path, capsys, text)
    assert needle in line


def test_missing_spec_file(tmp_path, capsys):
    code = command.main([str(tmp_path / "none.toml"), "--out", str(tmp_path / "o")])
    assert code == 2
    assert "sweep spec not found" in capsys.readouterr().err


def test_bad_cluster_values(tmp_path, capsys):
    line = _fail(tmp_path, capsys, BASE, "--cluster", "local:0")
    assert "worker count" in line
    line = _fail(tmp_path, capsys, BASE, "--cluster", "local:100000")
    assert "100000 worker processes on this machine, more than 64: pass --yes" in line
    line = _fail(tmp_path, capsys, BASE, "--jobs", "500")
    assert "--jobs asks for 500 worker processes" in line
    line = _fail(tmp_path, capsys, BASE, "--cluster", "somewhere")
    assert "scheduler address" in line
    # Through the library, so as not to wait the command's 10 s for nobody.
    spec = load_spec(_write(tmp_path, BASE))
    with pytest.raises(engine.ClusterError, match="cannot reach the cluster at tcp://127.0.0.1:9"):
        run_sweep(spec, tmp_path / "out", "tcp://127.0.0.1:9", connect_timeout_s=1.0)
    assert not (tmp_path / "out").exists()  # It failed before the first run: nothing made.


def test_record_selector_must_match(tmp_path, capsys):
    line = _fail(tmp_path, capsys, BASE, "--record", "controller=nope")
    assert "matches no cell" in line
    line = _fail(tmp_path, capsys, BASE, "--record", "colour=red")
    assert "unknown column 'colour'" in line


def test_invalid_sweep_is_a_qp_servo_error():
    from qp_servo.exceptions import QpServoError

    assert issubclass(InvalidSweep, QpServoError)
    assert issubclass(engine.ClusterError, InvalidSweep)


def test_shipped_specs_load():
    from pathlib import Path

    folder = Path(__file__).resolve().parents[1] / "benchmarks" / "specs"
    sizes = {p.stem: len(load_spec(p).cells()) for p in sorted(folder.glob("*.toml"))}
    assert sizes == {
        "marker_start_poses_free_camera": 800,
        "marker_start_poses_puma": 800,
        "qp_pareto": 160,
        "qp_pareto_psd": 40,
        "qp_pareto_reference": 30,
        "qp_weights": 480,
        "qp_weights_jump": 90,
        "robustness": 720,
        "robustness_drop": 120,
    }


def test_robot_key_picks_the_robot_and_keeps_arm_cell_ids():
    base = {"controllers": ["pbvs"], "scenarios": ["marker_textbook"], "seeds": 2}
    arm = parse_spec(base)
    same = parse_spec(base | {"robot": "arm"})
    free = parse_spec(base | {"robot": "free-camera"})
    assert [c.cell_id for c in arm.cells()] == [c.cell_id for c in same.cells()]
    assert {c.robot for c in free.cells()} == {"free-camera"}
    assert not {c.cell_id for c in free.cells()} & {c.cell_id for c in arm.cells()}
    with pytest.raises(InvalidSweep, match="robot must be one of"):
        parse_spec(base | {"robot": "drone"})


def test_the_first_estimate_says_what_it_leaves_out(tmp_path, capsys):
    """Before the sweep: the control steps at the nominal rate, said to leave out the
    workers' start-up and each run's set-up; then the progress line's estimate, from
    the finished runs' own times, says how many runs it rests on."""
    spec = load_spec(_write(tmp_path, QP_ONLY))  # 2 cells of 25 steps.
    line = command.estimate(spec, 2)
    steps_s = 50 / (engine.STEPS_PER_S * 2)
    assert f"first estimate {steps_s:.0f} s on 2 local workers" in line
    assert "start-up and each run's set-up not counted" in line
    show = engine._progress_bar(2)
    show(engine.SweepStatus(2, 0, 1, 0, 1, 9.0, 4.0, {"wall_s": 8.0}))
    assert "est. 4 s more (from 1 run)" in capsys.readouterr().err
