"""Hostile but fair input: exit 2 with one line before any work, exit 3 for instability, and no file
written or replaced on any failure.

Most cases run ``sandbox.cli.main`` in this process: they are refused before the runtime starts,
or run in the session's f64 CPU runtime (``--precision f64``). Signals, file-size limits and the
GPU probe run in a subprocess.
"""
import json
import os
import resource
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import sandbox
from sandbox import cli
from sandbox.atomic import Staged, StagedFolder, write_text
from sandbox.exercise import is_stub
from sandbox.params import resolve

from helpers import REPO

STUB = os.path.join(REPO, "lessons", "particles", "exercise.py")
QUICK = ["--scene", "projectile", "--frames", "2", "--size", "16", "--precision", "f64"]


def files(folder):
    """{relative path: (bytes, mode)} of every file under ``folder``, hidden ones included."""
    out = {}
    for root, _, names in os.walk(folder):
        for name in names:
            path = os.path.join(root, name)
            with open(path, "rb") as f:
                out[os.path.relpath(path, folder)] = (f.read(), os.stat(path).st_mode & 0o777)
    return out


def one_line(err):
    lines = [ln for ln in err.strip().splitlines() if ln.strip()]
    assert len(lines) == 1, err
    assert "Traceback" not in err and "sandbox: sandbox:" not in err
    assert len(lines[0]) < 400, lines[0]
    return lines[0]


@pytest.fixture
def sandbox_cli(tmp_path, monkeypatch, capsys):
    """``sandbox ARGS`` in this process, in ``tmp_path``: (exit code, stdout, stderr)."""
    monkeypatch.chdir(tmp_path)

    def run(*args):
        code = cli.main([str(a) for a in args])
        out, err = capsys.readouterr()
        return code, out, err
    return run


def refused(run, tmp_path, *args, words=()):
    """Exit 2 with one line holding ``words``, and ``tmp_path`` exactly as before."""
    before = files(tmp_path)
    code, out, err = run(*args)
    line = one_line(err)
    assert code == 2, (args, err)
    for word in words:
        assert word in line, (word, line)
    assert files(tmp_path) == before
    return line


# -- the table, row by row ---------------------------------------------------------------

def test_the_unedited_stub_runs_the_lessons_own_functions_saying_so_in_one_line(sandbox_cli, tmp_path):
    code, out, err = sandbox_cli("render", "particles", "--with", STUB, *QUICK, "--out", "s.gif")
    assert code == 0, err
    line = one_line(err)
    assert "not written yet in exercise.py" in line and "acceleration" in line and "lesson's own" in line
    assert "wrote s.gif" in out and (tmp_path / "s.gif").stat().st_size > 0


def test_a_stub_is_told_from_a_written_function():
    from lessons.particles import exercise, scene
    for name in ("acceleration", "explicit_euler_step", "symplectic_euler_step", "verlet_step"):
        assert is_stub(getattr(exercise, name)), name
        assert not is_stub(getattr(scene, name)), name


def test_arch_gpu_without_a_gpu_falls_back_with_one_warning(tmp_path):
    done = subprocess.run([sys.executable, "-m", "sandbox.cli", "render", "particles", "--arch", "gpu",
                           "--frames", "1", "--size", "16", "--out", "g.gif"],
                          cwd=tmp_path, capture_output=True, text=True, timeout=120,
                          env=dict(os.environ, PYTHONPATH=REPO))
    assert done.returncode == 0, done.stderr
    if done.stderr.strip():  # silent where a GPU exists
        assert one_line(done.stderr) == ("sandbox: warning: no GPU found (tried CUDA, Vulkan and Metal), "
                                         "running on the CPU")
    assert (tmp_path / "g.gif").exists()


@pytest.mark.parametrize("args, words", [
    (["--size", "65536"], ["size=65536", "[16, 4096]"]),
    (["--size", "100000"], ["size=100000", "[16, 4096]"]),
    (["--size", "8"], ["size=8"]),
    (["--frames", "100001"], ["frames=100001", "[1, 10000]"]),
    (["--frames", "0"], ["frames=0"]),
    (["--frames", "10000", "--size", "4096"], ["1.68e+11 pixels", "at most 4.29e+09"]),
    (["--fps", "60"], ["fps=60", "[1, 50]"]),
    (["--seed", "4294967296"], ["seed=4294967296", "[0, 2147483647]"]),
    (["--seed", "-1"], ["seed=-1"]),
    (["--threads", "0"], ["threads=0"]),
    (["--threads", str(10**12)], ["threads="]),
    (["--out", ""], ["empty", ".gif"]),
    (["--out", "x" * 300 + ".gif"], ["304 bytes long", "at most 255"]),
    (["--with", "notpy.txt"], ["not a Python file", ".py"]),
    (["--with", "missing.py"], ["not a file"]),
    (["--metrics", "m.txt"], [".csv"]),
    (["--metrics", "adir"], ["folder"]),
    (["--out", "nowhere/o.gif"], ["does not exist"]),
    (["--out", "adir"], ["is a folder"]),
    (["--out", "/sys/o.gif"], ["not writable"]),  # sysfs refuses new files, even to root
    (["--frames", "x"], ["render: argument --frames: invalid int value: 'x'"]),
])
def test_render_options_are_refused_before_the_runtime_starts(sandbox_cli, tmp_path, args, words):
    (tmp_path / "notpy.txt").write_text("print(1)\n")
    (tmp_path / "adir").mkdir()
    (tmp_path / "o.gif").write_bytes(b"old gif")
    refused(sandbox_cli, tmp_path, "render", "particles", *args, words=words)


def test_play_size_and_state_path_are_refused_before_the_window_opens(sandbox_cli, tmp_path):
    refused(sandbox_cli, tmp_path, "play", "particles", "--size", "65536", words=["[16, 4096]"])
    refused(sandbox_cli, tmp_path, "play", "particles", "--state-out", "s.txt", words=[".npz"])


def test_numpy_scalars_are_numbers_and_non_finite_counts_or_odd_scenes_a_param_error():
    cls = sandbox.scene_class("particles")
    p = resolve(cls.PARAMS, cls.PRESETS, "default",
                dict(n_particles=np.int64(5), dt=np.float32(0.01), gravity=np.float64(3), ground=np.bool_(False)),
                "particles")
    assert (p.n_particles, type(p.n_particles), p.dt, p.ground) == (5, int, float(np.float32(0.01)), False)
    for bad, word in ((dict(n_particles=float("inf")), "n_particles=inf"),
                      (dict(n_particles=float("nan")), "n_particles=nan"),
                      (dict(n_particles=np.float64(2.5)), "n_particles="),
                      (dict(ground=np.int64(1)), "ground="),
                      (dict(dt=np.float32("nan")), "dt=")):
        with pytest.raises(sandbox.ParamError, match=word):
            resolve(cls.PARAMS, cls.PRESETS, "default", bad, "particles")
    for scene in (["x"], None, 3):
        with pytest.raises(sandbox.ParamError, match="not a preset"):
            sandbox.load("particles", scene=scene)


def test_init_refuses_a_seed_or_thread_count_taichi_cannot_take():
    for kwargs, word in ((dict(seed=2**64), "seed="), (dict(seed=2**31), "seed="), (dict(threads=2**40), "threads=")):
        with pytest.raises(sandbox.ParamError, match=word):
            sandbox.init(arch="cpu", precision="f64", **kwargs)


def test_a_failed_write_of_the_csv_or_gif_replaces_neither(tmp_path):
    """Under a file-size limit the GIF (larger than the limit) fails after the CSV (smaller) was
    written: neither old file is replaced, no temporary file is left."""
    (tmp_path / "o.gif").write_bytes(b"old gif")
    (tmp_path / "m.csv").write_text("old csv\n")
    before = files(tmp_path)
    limit = 4096

    def small_files():
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, resource.getrlimit(resource.RLIMIT_FSIZE)[1]))

    done = subprocess.run([sys.executable, "-m", "sandbox.cli", "render", "particles", "--frames", "3",
                           "--size", "512", "--out", "o.gif", "--metrics", "m.csv"],
                          cwd=tmp_path, capture_output=True, text=True, timeout=120, preexec_fn=small_files,
                          env=dict(os.environ, PYTHONPATH=REPO))
    assert done.returncode == 1
    assert "File too large" in one_line(done.stderr)
    assert files(tmp_path) == before


def test_a_failed_bench_json_write_leaves_the_old_file(tmp_path):
    (tmp_path / "b.json").write_text('{"old": 1}')
    before = files(tmp_path)

    def one_byte_files():
        resource.setrlimit(resource.RLIMIT_FSIZE, (1, resource.getrlimit(resource.RLIMIT_FSIZE)[1]))

    done = subprocess.run([sys.executable, "-m", "sandbox.cli", "bench", "particles", "--json", "b.json"],
                          cwd=tmp_path, capture_output=True, text=True, timeout=120, preexec_fn=one_byte_files,
                          env=dict(os.environ, PYTHONPATH=REPO))
    assert done.returncode == 1 and "File too large" in one_line(done.stderr)
    assert files(tmp_path) == before
    assert json.loads((tmp_path / "b.json").read_text()) == {"old": 1}


@pytest.mark.parametrize("target, words", [
    ("/nonexistent/b.json", ["does not exist"]),
    ("adir", ["is a folder"]),
    ("b.txt", [".json"]),
    ("/sys/b.json", ["not writable"]),
])
def test_bench_json_is_checked_before_the_bench(sandbox_cli, tmp_path, target, words):
    (tmp_path / "adir").mkdir()
    refused(sandbox_cli, tmp_path, "bench", "particles", "--json", target, words=words)


def test_bench_refuses_an_unknown_lesson_first(sandbox_cli, tmp_path):
    refused(sandbox_cli, tmp_path, "bench", "nosuch", words=["unknown lesson 'nosuch'", "core"])


def test_a_non_python_submission_is_refused_for_every_command_that_takes_one(sandbox_cli, tmp_path):
    (tmp_path / "notpy.txt").write_text("x = 1\n")
    for command in (["render", "particles"], ["play", "particles"], ["study", "particles"]):
        refused(sandbox_cli, tmp_path, *command, "--with", "notpy.txt", words=["not a Python file"])
    with pytest.raises(sandbox.SandboxError, match="not a Python file"):
        from sandbox.submission import install
        install("particles", tmp_path / "notpy.txt")


def test_free_text_parameters_are_described_by_their_own_doc():
    wanted = {"fem": ("outline", "mesh_file"), "ragdoll": ("extra_joints", "obstacles"),
              "pregenerated": ("targets",)}
    for lesson, names in wanted.items():
        params = {p.name: p for p in sandbox.scene_class(lesson).PARAMS}
        for name in names:
            allowed = params[name].allowed()
            assert "number" not in allowed and params[name].doc in allowed, (lesson, name, allowed)
    with pytest.raises(sandbox.ParamError, match="outline=123 .*allowed: a text — blob: polygon"):
        sandbox.load("fem", outline=123)


@pytest.mark.parametrize("args, words", [
    (["report", "--out", "afile"], ["is a file, not a folder"]),
    (["report", "--out", "/proc/rep"], ["cannot be made"]),
    (["report", "--out", "/sys/rep"], ["cannot be made", "not writable"]),
    (["report", "--out", "nowhere/rep"], ["does not exist"]),
    (["report", "--quick", "--lesson", "nosuch", "--out", "rep"], ["unknown lesson 'nosuch'"]),
    (["study", "particles", "--out", "afile"], ["is a file, not a folder"]),
    (["study", "particles", "--out", "/sys/st"], ["not writable"]),
    (["study", "particles", "--out", "nowhere/st"], ["does not exist"]),
])
def test_output_folders_are_checked_first_and_nothing_is_left(sandbox_cli, tmp_path, args, words):
    (tmp_path / "afile").write_text("a file\n")
    refused(sandbox_cli, tmp_path, *args, words=words)


def test_a_legal_long_name_is_written_with_a_short_temporary_name(sandbox_cli, tmp_path):
    name = "n" * 240 + ".gif"  # 244 characters: legal, but not with 19 more
    code, out, err = sandbox_cli("render", "particles", *QUICK, "--out", name, "--metrics", "m" * 240 + ".csv")
    assert code == 0, err
    assert sorted(os.listdir(tmp_path)) == sorted([name, "m" * 240 + ".csv"])


def test_contradictory_radius_and_box_width_are_refused(sandbox_cli, tmp_path):
    refused(sandbox_cli, tmp_path, "render", "particles", "--precision", "f64", "--set", "box_width=0.1",
            "--set", "radius=1", words=["radius=1", "box_width=0.1", "box_width/2"])


def test_written_files_get_the_users_umask(sandbox_cli, tmp_path):
    old = os.umask(0o022)
    try:
        code, _, err = sandbox_cli("render", "particles", *QUICK, "--out", "o.gif", "--metrics", "m.csv")
        assert code == 0, err
        assert {name: mode for name, (_, mode) in files(tmp_path).items()} == {"o.gif": 0o644, "m.csv": 0o644}
        os.umask(0o027)
        write_text(tmp_path / "r.json", "{}")
        assert (tmp_path / "r.json").stat().st_mode & 0o777 == 0o640
    finally:
        os.umask(old)


def test_api_paths_may_be_pathlib_paths(tmp_path):
    scene = sandbox.load("particles", "projectile")
    rec = sandbox.render(scene, tmp_path / "p.gif", frames=2, size=16, metrics=tmp_path / "p.csv")
    assert len(rec) == 3
    assert sorted(os.listdir(tmp_path)) == ["p.csv", "p.gif"]
    assert len((tmp_path / "p.csv").read_text().splitlines()) == 4


# -- argparse and --set: one readable line ---------------------------------------------------------

def test_argparse_errors_say_sandbox_once(sandbox_cli, tmp_path):
    line = refused(sandbox_cli, tmp_path, "render", "particles", "--bogus")
    assert line.startswith("sandbox: ") and not line.startswith("sandbox: sandbox")
    refused(sandbox_cli, tmp_path, "frobnicate", words=["invalid choice: 'frobnicate'"])


@pytest.mark.parametrize("value, words", [
    ("dt=nan", ["dt=nan", "(0, 0.1]"]),
    ("dt=inf", ["dt=inf"]),
    ("dt=-inf", ["dt=-inf"]),
    ("gravity=1e308", ["gravity=1e+308", "[0, 1000]"]),
    ("dt=", ["dt=''", "not a number"]),
    ("substeps=many", ["substeps='many'", "not an integer"]),
    ("ground=maybe", ["true or false"]),
    ("poisson=0.3", ["unknown parameter 'poisson'"]),
    ("=3", ["name=value"]),
    ("dt", ["name=value"]),
    ("substeps=" + "9" * 100_000, ["100000 characters", "not an integer"]),
    ("radius=" + "x" * 100_000, ["100000 characters", "not a number"]),
    ("x" * 100_000 + "=1", ["unknown parameter", "100000 characters"]),
])
def test_bad_set_values_are_one_short_line(sandbox_cli, tmp_path, value, words):
    refused(sandbox_cli, tmp_path, "render", "particles", "--precision", "f64", "--set", value,
            "--out", "o.gif", words=words)


def test_a_repeated_set_is_refused(sandbox_cli, tmp_path):
    refused(sandbox_cli, tmp_path, "render", "particles", "--precision", "f64", "--set", "radius=0.1",
            "--set", "radius=0.2", words=["given twice", "0.1", "0.2"])


def test_an_instability_exits_3_and_keeps_the_old_files(sandbox_cli, tmp_path):
    (tmp_path / "o.gif").write_bytes(b"old gif")
    (tmp_path / "m.csv").write_text("old csv\n")
    before = files(tmp_path)
    code, _, err = sandbox_cli("render", "particles", "--scene", "projectile", "--frames", "30", "--size", "16",
                               "--precision", "f64", "--set", "integrator=explicit_euler",
                               "--set", "damping=1000", "--set", "dt=0.004", "--set", "substeps=1",
                               "--out", "o.gif", "--metrics", "m.csv")
    assert code == 3, err
    assert "unstable at frame" in one_line(err)
    assert files(tmp_path) == before


# -- staged writes ------------------------------------------------------------------------------

def test_staged_files_are_all_or_nothing(tmp_path):
    (tmp_path / "a.csv").write_text("old a")
    with pytest.raises(RuntimeError):
        with Staged() as out:
            out.write_text(tmp_path / "a.csv", "new a")
            out.write_text(tmp_path / "b.gif", "new b")
            raise RuntimeError("the second file failed")
    assert files(tmp_path) == {"a.csv": (b"old a", files(tmp_path)["a.csv"][1])}


def test_a_staged_folder_appears_complete_or_not_at_all(tmp_path):
    with pytest.raises(RuntimeError):
        with StagedFolder(tmp_path / "rep") as stage:
            Path(stage.path, "index.html").write_text("half")
            raise RuntimeError("a bench failed")
    assert os.listdir(tmp_path) == []
    (tmp_path / "rep").mkdir()
    (tmp_path / "rep" / "mine.txt").write_text("the user's")
    with StagedFolder(tmp_path / "rep") as stage:
        os.mkdir(os.path.join(stage.path, "particles"))
        Path(stage.path, "particles", "a.gif").write_text("gif")
        Path(stage.path, "index.html").write_text("page")
        stage.commit(last="index.html")
    assert {k: v[0] for k, v in files(tmp_path / "rep").items()} == {
        "mine.txt": b"the user's", "index.html": b"page", os.path.join("particles", "a.gif"): b"gif"}


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into a chmod 0500 folder; /sys stands in above")
def test_a_read_only_folder_is_refused(sandbox_cli, tmp_path):
    folder = tmp_path / "ro"
    folder.mkdir()
    folder.chmod(0o500)
    try:
        refused(sandbox_cli, tmp_path, "render", "particles", "--out", folder / "o.gif", words=["not writable"])
    finally:
        folder.chmod(0o700)


# -- signals ------------------------------------------------------------------------------------

def _runtime_started(proc, timeout=120, cpu_seconds=5.0):
    """Wait until ``proc`` runs Taichi's thread pool and has spent ``cpu_seconds`` of CPU: past the
    start-up and the first frame's compile (a few CPU seconds, however loaded the machine), so that
    the signal lands in the render loop."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        with open(f"/proc/{proc.pid}/stat") as f:
            fields = f.read().rsplit(")", 1)[1].split()
        used = (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
        if len(os.listdir(f"/proc/{proc.pid}/task")) > 3 and used >= cpu_seconds:
            return
        time.sleep(0.05)
    raise AssertionError("the render did not start")


@pytest.mark.parametrize("signum, word", [(signal.SIGINT, "interrupted"), (signal.SIGTERM, "terminated")])
def test_a_signal_during_a_render_leaves_the_old_files(tmp_path, signum, word):
    (tmp_path / "o.gif").write_bytes(b"old gif")
    (tmp_path / "m.csv").write_text("old csv\n")
    before = files(tmp_path)
    proc = subprocess.Popen([sys.executable, "-m", "sandbox.cli", "render", "particles", "--frames", "10000",
                             "--size", "64", "--out", "o.gif", "--metrics", "m.csv"],
                            cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=dict(os.environ, PYTHONPATH=REPO))
    try:
        _runtime_started(proc)
        proc.send_signal(signum)
        _, err = proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert proc.returncode == 1, err
    assert word in one_line(err)
    assert files(tmp_path) == before


def test_the_gallery_checks_its_folder_and_lessons_first(tmp_path, monkeypatch, capsys):
    import importlib.util
    spec = importlib.util.spec_from_file_location("gallery", os.path.join(REPO, "demos", "gallery.py"))
    gallery = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(gallery)
    monkeypatch.chdir(tmp_path)
    (tmp_path / "afile").write_text("a file\n")
    before = files(tmp_path)
    for args, word in ((["--out", "afile"], "is a file"), (["--out", "g", "--lesson", "nosuch"], "unknown lesson"),
                       (["--out", "g", "--size", "65536"], "size=65536")):
        assert gallery.main(args) == 2
        assert word in one_line(capsys.readouterr().err)
    assert files(tmp_path) == before
