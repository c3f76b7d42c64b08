"""Every import in the project is the standard library, the project itself, or a package that
pyproject.toml declares: a fresh virtual environment installs exactly what the code needs.

The grader (``sandbox/grade.py``, ``sandbox/exercise.py``, each lesson's ``grading.py`` and
``exercise.py``) and the physics it runs import only the core ``dependencies``: a course that
installs the project without extras must grade every check. Benches, studies, demos, tests and the
notebook helpers (``sandbox/notebook.py``) may also use the extras.
"""
import ast
import glob
import os
import re
import sys

import pytest

from helpers import REPO

tomllib = pytest.importorskip("tomllib")  # Python 3.11+

PROJECT = {"sandbox", "lessons"}
TEST_MODULES = {os.path.splitext(os.path.basename(p))[0] for p in glob.glob(os.path.join(REPO, "tests", "*.py"))}
# Distributions whose import name differs from the distribution's name.
IMPORT_NAMES = {"pillow": "PIL", "pytest-xdist": "xdist"}


def _requirements():
    with open(os.path.join(REPO, "pyproject.toml"), "rb") as f:
        project = tomllib.load(f)["project"]

    def names(reqs):
        out = set()
        for req in reqs:
            dist = re.match(r"[A-Za-z0-9_.-]+", req).group(0).lower().replace("_", "-")
            out.add(IMPORT_NAMES.get(dist, dist.replace("-", "_")))
        return out

    core = names(project["dependencies"])
    extras = set().union(*(names(reqs) for reqs in project.get("optional-dependencies", {}).values()))
    return core, core | extras


def _top_level_imports(path):
    """Every absolute import in the file, top-level or inside functions, as (line, top name)."""
    tree = ast.parse(open(path, encoding="utf-8").read(), path)
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield node.lineno, alias.name.split(".")[0]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            yield node.lineno, node.module.split(".")[0]


def _python_files(*folders):
    """The project's own modules (tests/submissions holds students' files, broken on purpose)."""
    for folder in folders:
        for path in sorted(glob.glob(os.path.join(REPO, folder, "**", "*.py"), recursive=True)):
            if os.path.join("tests", "submissions") not in path:
                yield path


def _is_core_only(path):
    """The grader and the physics: everything but tests, demos, benches, studies, the report and
    the notebook helpers."""
    rel = os.path.relpath(path, REPO)
    name = os.path.basename(path)
    return not (rel.startswith(("tests", "demos"))
                or name.startswith(("bench", "study", "report", "notebook")))


def test_every_import_is_declared():
    core, declared = _requirements()
    stdlib = set(sys.stdlib_module_names)
    undeclared, outside_core = [], []
    files = list(_python_files("sandbox", "lessons", "demos", "tests"))
    assert len(files) > 50
    for path in files:
        for line, name in _top_level_imports(path):
            if name in stdlib or name in PROJECT or name in TEST_MODULES or name == "__future__":
                continue
            where = f"{os.path.relpath(path, REPO)}:{line} imports {name}"
            if name not in declared:
                undeclared.append(where)
            elif name not in core and _is_core_only(path):
                outside_core.append(where)
    assert not undeclared, "not declared in pyproject.toml: " + "; ".join(undeclared)
    assert not outside_core, "the grader and the lessons' physics may use only `dependencies`: " + \
        "; ".join(outside_core)


def test_the_check_sees_an_undeclared_import(tmp_path):
    """The walk finds imports inside functions too, where a lazy import of a missing package hides."""
    source = tmp_path / "lazy.py"
    source.write_text("import os\n\ndef f():\n    from scipy.spatial import cKDTree\n    return cKDTree\n")
    assert [name for _, name in _top_level_imports(str(source))] == ["os", "scipy"]
    core, declared = _requirements()
    assert "scipy" not in core and "taichi" in core and "PIL" in core
