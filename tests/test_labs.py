"""Every command that a lesson's LAB.md or LAB.sv.md quotes runs as written, from the repository
root's copy in a temporary folder, with the exit code the lab says (0 unless "# exits N")."""
import glob
import os
import re
import shlex
import shutil
import subprocess

import pytest

from helpers import REPO, run_cli

LABS = sorted(glob.glob(os.path.join(REPO, "lessons", "*", "LAB*.md")))


def lab_commands():
    """(lab file, command, expected exit code) for every command in a ```sh block, deduplicated
    across the languages of a lesson's lab."""
    seen, out = set(), []
    for path in LABS:
        text = open(path, encoding="utf-8").read()
        for block in re.findall(r"```sh\n(.*?)```", text, re.S):
            for line in block.strip().splitlines():
                command, _, comment = line.partition("#")
                command = command.strip()
                match = re.match(r"\s*exits (\d+)", comment)
                expected = int(match.group(1)) if match else 0
                if command and command not in seen:
                    seen.add(command)
                    out.append((os.path.relpath(path, REPO), command, expected))
    return out


def test_every_lesson_with_exercises_has_both_labs():
    for exercise in glob.glob(os.path.join(REPO, "lessons", "*", "exercise.py")):
        folder = os.path.dirname(exercise)
        assert os.path.exists(os.path.join(folder, "LAB.md")), folder
        assert os.path.exists(os.path.join(folder, "LAB.sv.md")), folder


@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    """A copy of the lessons and the test submissions, where the lab's relative paths resolve."""
    root = tmp_path_factory.mktemp("lab")
    shutil.copytree(os.path.join(REPO, "lessons"), root / "lessons")
    shutil.copytree(os.path.join(REPO, "tests", "submissions"), root / "tests" / "submissions")
    return root


@pytest.mark.parametrize("lab, command, expected", lab_commands(), ids=lambda v: str(v)[:60])
def test_lab_command_runs_as_written(workdir, lab, command, expected):
    argv = shlex.split(command)
    if argv[0] == "sandbox":  # as from a shell, in the long-lived CLI process where it can share one
        done = run_cli(*argv[1:], cwd=workdir, timeout=600)
    else:
        done = subprocess.run(argv, cwd=workdir, capture_output=True, text=True, timeout=600)
    assert done.returncode == expected, f"{lab}: {command}\n{done.stderr[-2000:]}"
