"""``qp-servo calibrate``: the intrinsics and hand-eye commands on synthetic folders (no
MuJoCo: the bench of qp_servo.calibration.synthetic), every refusal an exit 2 with one
line, and the simulated acquisition's own refusals."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import cv2
import numpy as np
import pytest

from qp_servo.calibration import (
    BoardRenderer,
    CalibrationBoard,
    calibration_poses,
    hand_eye_poses,
    load_mount,
)
from qp_servo.calibration.dataset import POSES_FILE, View, save_poses, write_image
from qp_servo.calibration.transforms import difference, invert, pose
from qp_servo.cli.main import main
from qp_servo.lens import Lens

SIZE = (640, 480)
K = np.array([[500.0, 0.0, 319.5], [0.0, 500.0, 239.5], [0.0, 0.0, 1.0]])
DIST = np.array([-0.2, 0.05, 0.0005, -0.0003, 0.0])
FLANGE_T_CAMERA = pose(np.array([0.05, -0.1, 0.7]), [0.02, -0.03, 0.06])
BASE_T_BOARD = pose(np.array([np.pi, 0.0, 0.2]), [0.5, 0.1, 0.0])


@pytest.fixture(scope="module")
def renderer() -> BoardRenderer:
    return BoardRenderer(CalibrationBoard(), K, DIST, SIZE, supersample=2)


def _hand_eye_folder(folder: Path, renderer: BoardRenderer, camera_T_boards) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    views = []
    for i, camera_T_board in enumerate(camera_T_boards):
        name = f"view_{i:03d}.png"
        write_image(folder / name, renderer.render(camera_T_board))
        flange = BASE_T_BOARD @ invert(camera_T_board) @ invert(FLANGE_T_CAMERA)
        views.append(View(name, flange))
    save_poses(folder / POSES_FILE, "flange", "base", views, renderer.board)
    return folder


@pytest.fixture(scope="module")
def calibration_folder(tmp_path_factory, renderer) -> Path:
    """10 intrinsic views plus 8 hand-eye views, with poses.json for the latter."""
    folder = tmp_path_factory.mktemp("calib")
    rng = np.random.default_rng(0)
    for i, camera_T_board in enumerate(calibration_poses(renderer, 10, rng)):
        write_image(folder / f"intrinsic_{i:02d}.png", renderer.render(camera_T_board))
    return folder


@pytest.fixture(scope="module")
def hand_eye_folder(tmp_path_factory, renderer) -> Path:
    rng = np.random.default_rng(1)
    return _hand_eye_folder(
        tmp_path_factory.mktemp("he"), renderer, hand_eye_poses(renderer, 8, rng)
    )


@pytest.fixture(scope="module")
def true_intrinsics(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("truth") / "intrinsics.json"
    Lens(*SIZE, K[0, 0], K[1, 1], K[0, 2] + 0.5, K[1, 2] + 0.5, tuple(DIST)).save(path)
    return path


def _hand_eye_argv(folder: Path, intrinsics: Path, tmp_path: Path) -> list[str]:
    return [
        "calibrate", "hand-eye", str(folder), "--intrinsics", str(intrinsics),
        "--out", str(tmp_path / "m.json"),
    ]  # fmt: skip


def _refused(argv: list[str], fragment: str, capsys) -> None:
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("qp-servo: error:") and "\n" not in err, err
    assert fragment in err, err


@pytest.mark.slow
def test_intrinsics_then_hand_eye_recover_the_camera_and_mount(
    calibration_folder, hand_eye_folder, tmp_path, capsys
):
    out = tmp_path / "eye.json"
    assert main(["calibrate", "intrinsics", str(calibration_folder), "--out", str(out)]) == 0
    report = capsys.readouterr().out
    assert "10 views" in report and "intrinsic_09.png" in report
    lens = Lens.load(out)
    assert lens.fx == pytest.approx(500.0, rel=2e-3) and abs(lens.cx - 320.0) < 1.0
    assert json.loads(out.read_text())["pixel_origin"] == "corner"
    yaml = tmp_path / "eye.yaml"
    assert main(["calibrate", "intrinsics", str(calibration_folder), "--out", str(yaml)]) == 0
    assert Lens.load(yaml).fx == pytest.approx(lens.fx, rel=1e-9)
    mount = tmp_path / "mount.json"
    argv = ["calibrate", "hand-eye", str(hand_eye_folder), "--intrinsics", str(out)]
    assert main([*argv, "--out", str(mount)]) == 0
    report = capsys.readouterr().out
    assert "tsai" in report and "daniilidis" in report and "view_007.png" in report
    record = load_mount(mount)
    assert record.parent == "flange"
    translation_mm, rotation_deg = difference(FLANGE_T_CAMERA, record.parent_T_camera)
    assert translation_mm < 1.0 and rotation_deg < 0.1
    assert main([*argv, "--out", str(mount), "--method", "andreff"]) == 0
    assert "mount (andreff)" in capsys.readouterr().out


def test_intrinsics_refuses_too_few_views(calibration_folder, tmp_path, capsys):
    few = tmp_path / "few"
    few.mkdir()
    for path in sorted(calibration_folder.glob("*.png"))[:3]:
        shutil.copy(path, few)
    _refused(
        ["calibrate", "intrinsics", str(few), "--out", str(tmp_path / "k.json")],
        "3 usable views, at least 8 needed",
        capsys,
    )


@pytest.mark.slow
def test_intrinsics_refuses_too_few_corners(calibration_folder, tmp_path, capsys):
    """Views showing only a corner of the board (4 corners each) are skipped, named,
    and leave too few views."""
    cropped = tmp_path / "cropped"
    cropped.mkdir()
    renderer = BoardRenderer(CalibrationBoard(), K, None, SIZE)
    for i in range(9):
        camera_T_board = pose(np.array([0.0, 0.1 * (i % 3 - 1), 0.0]), [-0.11, -0.085, 0.3])
        image = renderer.render(camera_T_board)
        seen = renderer.project(camera_T_board, distorted=False)
        keep = np.zeros(image.shape, dtype=bool)
        centre = seen[0].astype(int)  # Keep the area around corner 0 only.
        keep[max(centre[1] - 45, 0) : centre[1] + 45, max(centre[0] - 45, 0) : centre[0] + 45] = 1
        image[~keep] = 128
        write_image(cropped / f"crop_{i}.png", image)
    _refused(
        ["calibrate", "intrinsics", str(cropped), "--out", str(tmp_path / "k.json")],
        "fewer than 6",
        capsys,
    )


def test_intrinsics_refuses_mixed_image_sizes(calibration_folder, tmp_path, capsys):
    mixed = tmp_path / "mixed"
    shutil.copytree(calibration_folder, mixed)
    image = cv2.imread(str(mixed / "intrinsic_00.png"))
    cv2.imwrite(str(mixed / "intrinsic_00.png"), cv2.resize(image, (800, 600)))
    _refused(
        ["calibrate", "intrinsics", str(mixed), "--out", str(tmp_path / "k.json")],
        "the images have different sizes: 800x600 (intrinsic_00.png), 640x480",
        capsys,
    )


@pytest.mark.slow
@pytest.mark.parametrize(
    "flags", [["--dictionary", "DICT_4X4_100"], ["--squares", "5x4"], ["--dictionary", "4X4_1000"]]
)
def test_intrinsics_refuses_a_board_that_matches_nothing(
    calibration_folder, tmp_path, capsys, flags
):
    _refused(
        ["calibrate", "intrinsics", str(calibration_folder), "--out", str(tmp_path / "k.json")]
        + flags,
        "no board corner found in any of the 10 images",
        capsys,
    )


@pytest.mark.parametrize(
    ("argv", "fragment"),
    [
        (["calibrate"], "calibrate needs a step"),
        (["calibrate", "intrinsics", "/no/such/dir", "--out", "k.json"], "is not a folder"),
        (["calibrate", "intrinsics", ".", "--squares", "12", "--out", "{tmp}/k.json"], "NXxNY"),
        (["calibrate", "collect", "--views", "0", "--out", "x"], "--views must be >= 1"),
        (
            ["calibrate", "collect", "--views", "2", "--distortion", "1,2", "--out", "x"],
            "4 or 5 numbers",
        ),
        (
            ["calibrate", "collect", "--views", "2", "--scene", "nowhere", "--out", "{tmp}/c"],
            "unknown scene 'nowhere'",
        ),
        (
            "calibrate collect --views 2 --scene fr3_sphere --distortion=0,-0.6,0,0 "
            "--out {tmp}/c".split(),
            "folds the 640x480 image",
        ),
        pytest.param(
            "calibrate collect --views 1 --scene fr3_sphere --distance 3 --out {tmp}/c".split(),
            "only 0 of 1 views reachable",
            marks=pytest.mark.slow,  # The reachability search tries every pose: long.
        ),
    ],
)
def test_bad_input_is_one_line_and_exit_2(argv, fragment, tmp_path, capsys):
    _refused([a.replace("{tmp}", str(tmp_path)) for a in argv], fragment, capsys)


def test_intrinsics_refuses_copies_of_one_image(calibration_folder, tmp_path, capsys):
    for i in range(12):
        shutil.copy(calibration_folder / "intrinsic_00.png", tmp_path / f"copy_{i:02d}.png")
    out = tmp_path / "k.json"
    _refused(
        ["calibrate", "intrinsics", str(tmp_path), "--out", str(out)],
        "copy_01.png: the same board pose as copy_00.png",
        capsys,
    )
    assert not out.exists()


def test_intrinsics_warns_when_the_image_corners_are_not_covered(
    calibration_folder, tmp_path, capsys
):
    """The same views with the image's left 120 px blanked: calibrated, with the report's
    coverage line and one warning line naming the two left corners (and the top right,
    which these 10 views never reach)."""
    for path in sorted(calibration_folder.glob("*.png")):
        image = cv2.imread(str(path))
        image[:, :120] = 255
        cv2.imwrite(str(tmp_path / path.name), image)
    out = tmp_path / "k.json"
    assert main(["calibrate", "intrinsics", str(tmp_path), "--out", str(out)]) == 0
    captured = capsys.readouterr()
    assert "image corners 1 of 4 (uncovered: top-left, top-right, bottom-left)" in captured.out
    warnings = [line for line in captured.err.splitlines() if "warning" in line]
    assert len(warnings) == 1 and "top-left, top-right, bottom-left corners" in warnings[0]
    assert out.exists()


def test_intrinsics_refuses_an_empty_folder(tmp_path, capsys):
    _refused(
        ["calibrate", "intrinsics", str(tmp_path), "--out", str(tmp_path / "k.json")],
        "no image in",
        capsys,
    )


def test_hand_eye_refuses_too_few_poses(renderer, tmp_path, true_intrinsics, capsys):
    rng = np.random.default_rng(2)
    folder = _hand_eye_folder(tmp_path / "three", renderer, hand_eye_poses(renderer, 3, rng))
    _refused(
        _hand_eye_argv(folder, true_intrinsics, tmp_path), "3 poses, at least 5 needed", capsys
    )


def test_hand_eye_refuses_rotations_about_one_axis(renderer, tmp_path, true_intrinsics, capsys):
    """The flange turning about its own z only (a wrist joint): degenerate."""
    start = BASE_T_BOARD @ invert(pose(np.zeros(3), [-0.12, -0.09, 0.35])) @ invert(FLANGE_T_CAMERA)
    angles = np.deg2rad([-20, -10, 0, 10, 20, 30])
    flanges = [start @ pose(np.array([0.0, 0.0, a]), np.zeros(3)) for a in angles]
    boards = [invert(f @ FLANGE_T_CAMERA) @ BASE_T_BOARD for f in flanges]
    folder = _hand_eye_folder(tmp_path / "one_axis", renderer, boards)
    _refused(_hand_eye_argv(folder, true_intrinsics, tmp_path), "about nearly one axis", capsys)


def test_hand_eye_refuses_bad_folders_and_files(hand_eye_folder, tmp_path, true_intrinsics, capsys):
    out = str(tmp_path / "m.json")
    no_poses = tmp_path / "no_poses"
    no_poses.mkdir()
    cases = [
        ([str(no_poses), "--intrinsics", str(true_intrinsics)], "poses.json: cannot be read"),
        ([str(hand_eye_folder), "--intrinsics", str(tmp_path / "none.json")], "cannot be read"),
    ]
    missing = tmp_path / "missing"
    shutil.copytree(hand_eye_folder, missing)
    (missing / "view_003.png").unlink()
    cases.append(([str(missing), "--intrinsics", str(true_intrinsics)], "view_003.png: cannot"))
    other = tmp_path / "other.json"
    Lens(800, 600, 500.0, 500.0, 400.0, 300.0).save(other)
    cases.append(([str(hand_eye_folder), "--intrinsics", str(other)], "intrinsics are for 800x600"))
    malformed = tmp_path / "malformed"
    shutil.copytree(hand_eye_folder, malformed)
    data = json.loads((malformed / POSES_FILE).read_text())
    data["views"][2]["base_T_parent"] = [[1, 0], [0, 1]]
    (malformed / POSES_FILE).write_text(json.dumps(data))
    cases.append(([str(malformed), "--intrinsics", str(true_intrinsics)], "views[2].base_T_parent"))
    bad_k = tmp_path / "bad.json"
    bad_k.write_text('{"pixel_origin": "corner", "width": 640}')
    cases.append(([str(hand_eye_folder), "--intrinsics", str(bad_k)], "missing field 'height'"))
    for argv, fragment in cases:
        _refused(["calibrate", "hand-eye", *argv, "--out", out], fragment, capsys)


def test_hand_eye_refuses_unsynchronised_poses(hand_eye_folder, tmp_path, true_intrinsics, capsys):
    """Flange poses shifted by one view against the images: the pairs' angles disagree."""
    shifted = tmp_path / "shifted"
    shutil.copytree(hand_eye_folder, shifted)
    data = json.loads((shifted / POSES_FILE).read_text())
    matrices = [v["base_T_parent"] for v in data["views"]]
    for view, matrix in zip(data["views"], matrices[1:] + matrices[:1], strict=True):
        view["base_T_parent"] = matrix
    (shifted / POSES_FILE).write_text(json.dumps(data))
    _refused(_hand_eye_argv(shifted, true_intrinsics, tmp_path), "paired wrongly", capsys)


def test_hand_eye_drops_a_corrupted_view_and_refuses_an_absurd_one(
    hand_eye_folder, tmp_path, true_intrinsics, capsys
):
    """One view's flange pose 1 m off: the mount is still right and the view named on
    stderr; 1e300 m: one line naming the view, no mount written."""
    corrupted = tmp_path / "corrupted"
    shutil.copytree(hand_eye_folder, corrupted)
    data = json.loads((corrupted / POSES_FILE).read_text())
    data["views"][5]["base_T_parent"][0][3] += 1.0
    (corrupted / POSES_FILE).write_text(json.dumps(data))
    argv = _hand_eye_argv(corrupted, true_intrinsics, tmp_path)
    assert main(argv) == 0
    err = capsys.readouterr().err
    assert "qp-servo: warning: dropped view_005.png" in err and "Traceback" not in err
    mount = load_mount(tmp_path / "m.json").parent_T_camera
    assert difference(FLANGE_T_CAMERA, mount)[0] < 1.0
    (tmp_path / "m.json").unlink()
    data["views"][5]["base_T_parent"][0][3] = 1e300
    (corrupted / POSES_FILE).write_text(json.dumps(data))
    _refused(argv, "view_005.png: base_T_flange is 1e+300 m from", capsys)
    assert not (tmp_path / "m.json").exists()


@pytest.mark.parametrize("step", [[], ["collect"], ["intrinsics"], ["hand-eye"]])
def test_help_on_every_step(step, capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["calibrate", *step, "--help"])
    assert exit_info.value.code == 0
    assert "usage: qp-servo calibrate" in capsys.readouterr().out


def test_collect_help_names_only_what_collect_takes_and_the_frames_it_writes(capsys):
    """collect reads no scenario and moves no law; its poses are in the frame the
    arm's first joint hangs from (world for the built-in arms and a free camera)."""
    with pytest.raises(SystemExit):
        main(["calibrate", "collect", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "scenario" not in text and "--velocity-limit" not in text
    assert "default sphere_tracking, or free_camera_sphere with --robot free-camera" in text
    assert "the fixed frame the arm's first joint hangs from" in text
