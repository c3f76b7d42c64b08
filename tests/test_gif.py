"""GIF writing: what goes in comes back (frames, size, timing, loop), and a failed or refused write
leaves nothing behind and never replaces a good file."""
import os

import imageio.v3 as iio
import numpy as np
import pytest

import sandbox
from sandbox.gif import GifWriter, check_writable


def frames(n=5, size=(48, 64)):
    """n distinct frames (a bar moving right over a soft gradient), uint8 (height, width, 3)."""
    h, w = size
    base = np.zeros((h, w, 3), np.uint8)
    base[..., 0] = np.linspace(40, 220, w, dtype=np.uint8)
    base[..., 2] = 180
    out = []
    for k in range(n):
        f = base.copy()
        f[10:30, 4 + 8 * k:12 + 8 * k] = (250, 240, 20)
        out.append(f)
    return out


def write(path, frames_, **kwargs):
    with GifWriter(path, **kwargs) as gif:
        for f in frames_:
            gif.append(f)


def test_round_trip_frames_size_timing_and_loop(tmp_path):
    path = tmp_path / "a.gif"
    sent = frames(5)
    write(path, sent, fps=20)
    back = iio.imread(path, index=None)
    assert back.shape == (5, 48, 64, 3)
    assert np.abs(back.astype(int) - np.stack(sent)).mean() < 3
    metas = [iio.immeta(path, index=k) for k in range(5)]
    assert [m["duration"] for m in metas] == [50] * 5
    assert metas[0]["loop"] == 0
    assert sorted(os.listdir(tmp_path)) == ["a.gif"]


def test_centisecond_delays_keep_the_real_time_length(tmp_path):
    path = tmp_path / "b.gif"
    write(path, frames(6), fps=30, loop=3)
    durations = [iio.immeta(path, index=k)["duration"] for k in range(6)]
    assert durations == [30, 40, 30, 30, 40, 30]  # 1000/30 ms, whole centiseconds, error carried
    assert sum(durations) == 200
    assert iio.immeta(path, index=0)["loop"] == 3


def test_a_single_frame_gif(tmp_path):
    path = tmp_path / "one.gif"
    write(path, frames(1), fps=10)
    assert iio.imread(path, index=None).shape == (1, 48, 64, 3)
    assert iio.immeta(path, index=0)["duration"] == 100


def test_an_exception_leaves_no_file_and_no_temporary(tmp_path):
    path = tmp_path / "c.gif"
    with pytest.raises(RuntimeError, match="boom"):
        with GifWriter(path) as gif:
            gif.append(frames(1)[0])
            raise RuntimeError("boom")
    assert os.listdir(tmp_path) == []


def test_a_failed_write_does_not_touch_an_existing_good_file(tmp_path):
    path = tmp_path / "d.gif"
    write(path, frames(3))
    good = path.read_bytes()
    with pytest.raises(sandbox.InstabilityError):
        with GifWriter(path) as gif:
            gif.append(frames(1)[0])
            raise sandbox.InstabilityError("energy grew", frame=1, metric="energy.total")
    assert path.read_bytes() == good
    assert sorted(os.listdir(tmp_path)) == ["d.gif"]


def test_abort_and_an_empty_writer_write_nothing(tmp_path):
    gif = GifWriter(tmp_path / "e.gif")
    gif.append(frames(1)[0])
    gif.abort()
    with pytest.raises(sandbox.SandboxError, match="no frames"):
        with GifWriter(tmp_path / "f.gif"):
            pass
    assert os.listdir(tmp_path) == []


@pytest.mark.parametrize("name, why", [
    ("missing/out.gif", "does not exist"),
    ("folder.gif", "is a folder"),
    ("out.png", "must end in .gif"),
])
def test_unwritable_paths_are_refused_before_anything_is_written(tmp_path, name, why):
    (tmp_path / "folder.gif").mkdir()
    with pytest.raises(sandbox.ParamError, match=why):
        check_writable(tmp_path / name)
    with pytest.raises(sandbox.ParamError, match=why):
        GifWriter(tmp_path / name)
    assert os.listdir(tmp_path) == ["folder.gif"]


@pytest.mark.skipif(os.geteuid() == 0, reason="root may write anywhere")
def test_read_only_folder_is_refused(tmp_path):
    tmp_path.chmod(0o500)
    try:
        with pytest.raises(sandbox.ParamError, match="not writable"):
            check_writable(tmp_path / "out.gif")
    finally:
        tmp_path.chmod(0o700)


def test_bad_frames_and_settings_are_refused(tmp_path):
    with pytest.raises(sandbox.ParamError, match="fps"):
        GifWriter(tmp_path / "g.gif", fps=60)
    with pytest.raises(sandbox.ParamError):
        with GifWriter(tmp_path / "g.gif") as gif:
            gif.append(frames(1)[0])
            gif.append(frames(1, size=(32, 32))[0])
    with pytest.raises(sandbox.ParamError, match="uint8"):
        with GifWriter(tmp_path / "g.gif") as gif:
            gif.append(np.zeros((8, 8, 3)))
    assert os.listdir(tmp_path) == []


def test_bench_figures_are_well_formed():
    from sandbox.bench_render import gif_figures
    figures = gif_figures(repeats=1)
    assert [f["unit"] for f in figures] == ["ms", "kB"]
    assert all(f["value"] > 0 for f in figures)
