"""`phasejax animate` and `phasejax.plotting.animate_barrel`: small clips, fast."""

import json
import os

import numpy as np
import pytest
from PIL import Image

from phasejax.cli import main
from phasejax.plotting import animate_barrel, animation, draw_barrel_animation


def run_cli(capsys, *args):
    with pytest.raises(SystemExit) as exit_info:
        main(list(args))
    out, err = capsys.readouterr()
    return exit_info.value.code, out, err


def test_api_gif_has_the_requested_frames(barrel1, tmp_path):
    path = tmp_path / "mode.gif"
    result = animate_barrel(barrel1, barrel1.default_params(), [0, 4, 0, 0, 0], 1.0, path, fps=10, frames=5,
                            figsize=(2.4, 1.2), dpi=40)
    assert result.frames == 5 and result.duration == pytest.approx(0.5)
    assert (result.t_start, result.t_end) == (0.0, pytest.approx(1.0))
    with Image.open(path) as gif:
        assert gif.format == "GIF" and gif.n_frames == 5
        assert gif.size == (96, 48)
        assert gif.info["duration"] == 100  # ms a frame at 10 fps


def test_two_rods_and_a_standing_view(barrel2, tmp_path):
    """Balls at rest on still rods: the view stands still and every frame is still written."""
    p = barrel2.default_params().replace(eps=0.0)
    ys = np.tile([0.3, 0.0, 0.2, 0.0, 0.2, -0.1, 0.0, -0.1], (3, 1))
    n = draw_barrel_animation(barrel2, p, [0.0, 0.5, 1.0], ys, tmp_path / "still.gif", figsize=(3.2, 1.6), dpi=30)
    with Image.open(tmp_path / "still.gif") as gif:
        assert n == 3 and gif.n_frames == 3


def test_cli_writes_the_gif_and_reports_it(capsys, tmp_path):
    path = tmp_path / "clip.gif"
    code, out, err = run_cli(capsys, "animate", "--model", "barrel1", "--a", "1.9", "--eps", "0.25",
                             "--y0", "0,4,0,0,0", "--t1", "2", "--frames", "4", "--fps", "5", "--out", str(path),
                             "--json")
    assert code == 0 and err == f"wrote {path}\n"
    summary = json.loads(out)
    assert summary["frames"] == 4 and summary["settle"] == 0.0 and summary["duration"] == pytest.approx(0.8)
    assert summary["mean_velocity"] > 0
    with Image.open(path) as gif:
        assert gif.n_frames == 4


@pytest.mark.parametrize("args,named,allowed", [
    (["--model", "barrel1", "--out", "{tmp}/clip.avi"], "--out = ", "must end in .gif"),
    (["--model", "barrel1", "--out", "{tmp}/missing/clip.gif"], "--out = ", "does not exist"),
    (["--model", "barrel1", "--out", "{tmp}/clip.mp4"], "--out = ", "needs ffmpeg"),
    (["--model", "fixed_rod", "--out", "{tmp}/clip.gif"], "--model = 'fixed_rod'", "only the rolling barrels"),
    (["--model", "barrel1", "--y0", "0,4,0", "--out", "{tmp}/clip.gif"], "--y0 = '0,4,0'", "needs 5 numbers"),
    (["--model", "barrel1", "--frames", "1", "--out", "{tmp}/clip.gif"], "--frames = 1", ">= 2"),
    (["--model", "barrel1", "--t1", "0", "--out", "{tmp}/clip.gif"], "--t1 = 0.0", "> 0"),
], ids=["suffix", "directory", "no-ffmpeg", "fixed-rod", "y0", "frames", "t1"])
def test_bad_input_exits_2_with_one_line(capsys, tmp_path, monkeypatch, args, named, allowed):
    monkeypatch.setattr(animation.shutil, "which", lambda name: None)  # as if ffmpeg were missing
    code, out, err = run_cli(capsys, "animate", *[a.format(tmp=tmp_path) for a in args])
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and err.startswith("phasejax: error: ")
    assert named in err and allowed in err
    assert list(tmp_path.iterdir()) == []  # nothing was left behind


def test_unwritable_path_exits_2(capsys, tmp_path, monkeypatch):
    """A file that cannot be opened for writing (here: refused as it is opened,
    so that the test also holds for root, whom file modes do not stop)."""
    def refuse(path, mode="r", *args, **kwargs):
        raise PermissionError(13, "Permission denied", str(path))

    monkeypatch.setattr(animation, "open", refuse, raising=False)
    code, out, err = run_cli(capsys, "animate", "--model", "barrel1", "--out", str(tmp_path / "clip.gif"))
    assert code == 2 and out == "" and err.count("\n") == 1
    assert "cannot be written (Permission denied)" in err
    assert list(tmp_path.iterdir()) == []


def test_mp4_goes_through_ffmpeg(barrel1, tmp_path, monkeypatch):
    """With an ffmpeg on the PATH the raw frames are piped to it (here a stand-in
    that stores its input, so the test needs no real ffmpeg)."""
    fake = tmp_path / "bin" / "ffmpeg"
    fake.parent.mkdir()
    fake.write_text('#!/bin/sh\nfor last; do :; done\necho "$@" > "$last.args"\ncat > "$last"\n')
    fake.chmod(0o755)
    monkeypatch.setenv("PATH", f"{fake.parent}{os.pathsep}{os.environ['PATH']}")
    path = tmp_path / "clip.mp4"
    ys = np.tile([0.0, 1.0, 0.1, 0.0, 0.0], (3, 1))
    n = draw_barrel_animation(barrel1, barrel1.default_params(), [0, 1, 2], ys, path, fps=4, figsize=(3.2, 1.6), dpi=30)
    assert n == 3 and path.stat().st_size == 3 * 96 * 48 * 4  # three RGBA frames of 96 × 48
    args = (tmp_path / "clip.mp4.args").read_text().split()
    assert args[args.index("-s") + 1] == "96x48" and args[args.index("-r") + 1] == "4" and "yuv420p" in args
