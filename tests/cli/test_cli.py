"""The command line: examples work, bad input gives one line and a non-zero exit."""

import subprocess
import sys

import cv2
import numpy as np
import pytest

from icub_aff_sim.cli import main
from icub_aff_sim.models import assets


def test_describe_prints_csv_for_a_real_image(tmp_path, capsys):
    img = np.zeros((200, 300), np.uint8)
    cv2.ellipse(img, (150, 100), (100, 50), 0, 0, 360, 255, -1)
    path = tmp_path / "ellipse.jpg"
    cv2.imwrite(str(path), img)
    assert main(["describe", str(path)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("image,convexity,eccentricity")
    values = dict(zip(lines[0].split(","), lines[1].split(","), strict=True))
    assert float(values["eccentricity"]) == pytest.approx(0.5, abs=0.02)  # b / a
    assert float(values["circularity"]) == pytest.approx(0.5, abs=0.03)  # ab / a^2


@pytest.mark.parametrize(
    "argv, message",
    [
        (["imagine", "spoon", "--out", "X"], "unknown shape 'spoon'; known shapes: straight"),
        (["imagine", "pear", "--views", "0", "--out", "X"], "--views must be at least 1"),
        (["describe", "/nonexistent/mask.png"], "cannot read image /nonexistent/mask.png"),
        (["describe", "m.png", "--threshold", "300"], "--threshold must be within 0..254"),
    ],
)
def test_errors_are_one_line_and_exit_2(argv, message, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and message in err
    assert not (tmp_path / "X").exists()  # nothing was written


def test_non_image_file_is_refused(tmp_path, capsys):
    bad = tmp_path / "notes.png"
    bad.write_text("not an image")
    assert main(["describe", str(bad)]) == 2
    assert "cannot read image" in capsys.readouterr().err


def test_missing_icub_models_says_how_to_install(monkeypatch):
    monkeypatch.setitem(sys.modules, "icub_models", None)
    assets.icub_share_dir.cache_clear()
    try:
        with pytest.raises(assets.AssetError, match="pip install icub-models"):
            assets.icub_mesh_dir()
    finally:
        assets.icub_share_dir.cache_clear()


def test_console_script_help_explains():
    out = subprocess.run(
        [sys.executable, "-m", "icub_aff_sim.cli", "imagine", "--help"],
        capture_output=True, text=True, check=True,
    ).stdout
    assert "--views" in out and "example:" in out
