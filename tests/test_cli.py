"""The sandbox command in subprocesses: few frames, real exit codes, nothing half-written."""
import os

import imageio.v3 as iio

from helpers import REPO, run_cli

SUBMISSIONS = os.path.join(REPO, "tests", "submissions", "particles")


def one_line(err):
    lines = [ln for ln in err.strip().splitlines() if ln.strip()]
    assert len(lines) == 1, err
    assert "Traceback" not in err
    return lines[0]


def test_list_and_info_describe_the_lessons():
    out = run_cli("list")
    assert out.returncode == 0 and "particles" in out.stdout and "projectile" in out.stdout
    out = run_cli("info", "particles", "--scene", "projectile", "--set", "integrator=verlet")
    assert out.returncode == 0, out.stderr
    for word in ("dt", "(0, 0.1]", "seconds per substep", "projectile", "energy.total", "x_prev", "total"):
        assert word in out.stdout
    # nine particles: x, v, x_prev are 9 × 2 × 4 bytes each in the demo's f32
    assert "72 B" in out.stdout


def test_render_writes_the_gif_and_metrics_and_prints_them(tmp_path):
    gif, csv = tmp_path / "p.gif", tmp_path / "p.csv"
    out = run_cli("render", "particles", "--scene", "projectile", "--frames", "5", "--size", "96",
                  "--fps", "25", "--out", gif, "--metrics", csv)
    assert out.returncode == 0, out.stderr
    assert "energy.total=" in out.stdout and str(gif) in out.stdout
    frames = iio.imread(gif, index=None)
    assert frames.shape == (5, 96, 96, 3)
    assert len(csv.read_text().strip().splitlines()) == 1 + 6  # header, frame 0 and 5 frames


def test_a_bad_parameter_exits_2_with_one_line_and_writes_nothing(tmp_path):
    for args, words in ((["--set", "dt=-1"], ["dt=-1.0", "(0, 0.1]"]),
                        (["--set", "wind=3"], ["unknown parameter 'wind'"]),
                        (["--set", "substeps=many"], ["substeps='many'", "not an integer"]),
                        (["--scene", "nope"], ["scene 'nope'", "projectile"]),
                        (["--frames", "x"], ["--frames"])):
        out = run_cli("render", "particles", *args, "--out", tmp_path / "x.gif")
        assert out.returncode == 2, (args, out.stderr)
        line = one_line(out.stderr)
        for word in words:
            assert word in line, (word, line)
    assert os.listdir(tmp_path) == []


def test_an_unwritable_output_is_refused_before_anything_runs(tmp_path):
    out = run_cli("render", "particles", "--out", tmp_path / "missing" / "x.gif")
    assert out.returncode == 2 and "missing" in one_line(out.stderr)
    out = run_cli("render", "particles", "--out", tmp_path)
    assert out.returncode == 2
    assert os.listdir(tmp_path) == []


def test_an_instability_exits_3_naming_frame_metric_and_limit_and_keeps_the_old_gif(tmp_path):
    gif = tmp_path / "p.gif"
    gif.write_bytes(b"a good old file")
    out = run_cli("render", "particles", "--scene", "projectile", "--set", "integrator=explicit_euler",
                  "--set", "damping=1000", "--set", "dt=0.004", "--set", "substeps=1", "--frames", "60",
                  "--out", gif)
    assert out.returncode == 3, out.stderr
    line = one_line(out.stderr)
    assert "frame" in line and "energy.total" in line and "damping·dt = 4 > 2" in line
    assert gif.read_bytes() == b"a good old file"
    assert sorted(os.listdir(tmp_path)) == ["p.gif"]


def test_with_a_submission_the_lesson_runs_the_students_functions(tmp_path):
    ok = run_cli("render", "particles", "--scene", "projectile", "--frames", "3", "--size", "64",
                 "--with", os.path.join(SUBMISSIONS, "reference.py"), "--out", tmp_path / "a.gif")
    assert ok.returncode == 0, ok.stderr
    # the slide's a·dt makes Verlet fall hundreds of times too fast: the guard stops it
    bad = run_cli("render", "particles", "--scene", "projectile", "--frames", "30", "--size", "64",
                  "--with", os.path.join(SUBMISSIONS, "missing_dt2.py"), "--out", tmp_path / "b.gif")
    assert bad.returncode == 3, bad.stderr
    assert not (tmp_path / "b.gif").exists()


def test_study_writes_csv_markdown_and_plot(tmp_path):
    out = run_cli("study", "particles", "--quick", "--out", tmp_path)
    assert out.returncode == 0, out.stderr
    assert sorted(os.listdir(tmp_path)) == ["particles-study.csv", "particles-study.md", "particles-study.png"]
    assert "Fitted slopes" in (tmp_path / "particles-study.md").read_text()
