"""The READMEs as documents: every picture and relative link they name exists, every function a
formula table points to is defined in the file it links, each lesson shows its pictures, the
pictures stay small, and no README or source carries measurement history or points outside the
repository. Text only: no Taichi, no rendering (``python3 demos/gallery.py --docs`` makes the
pictures)."""
import os
import re

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
LESSONS = sorted(d for d in os.listdir(os.path.join(ROOT, "lessons"))
                 if os.path.isfile(os.path.join(ROOT, "lessons", d, "README.md")))
READMES = ["README.md"] + [f"lessons/{name}/README.md" for name in LESSONS]
DOCS_BUDGET = 4_000_000   # bytes: the repository travels with a Taichi wheel to a GPU machine
HISTORY = re.compile(r"this round|last round|EPYC|Xeon|load average|measured here", re.IGNORECASE)

IMAGE = re.compile(r"!\[[^\]]*\]\(([^)\s]+)\)|<img\s[^>]*src=\"([^\"]+)\"")
LINK = re.compile(r"(?<!!)\[([^\]]*)\]\(([^)\s]+)\)")
CODE_NAME = re.compile(r"^`([A-Za-z_][A-Za-z0-9_.]*)`$")


def read(path):
    with open(os.path.join(ROOT, path), encoding="utf-8") as f:
        return f.read()


def local(target):
    """A link target inside the repository (no scheme, no pure anchor), without its anchor."""
    if re.match(r"^[a-z]+:", target) or target.startswith("#"):
        return None
    return target.split("#", 1)[0]


def images(readme):
    return [a or b for a, b in IMAGE.findall(read(readme))]


def resolve(readme, target):
    return os.path.normpath(os.path.join(ROOT, os.path.dirname(readme), target))


@pytest.mark.parametrize("readme", READMES)
def test_every_picture_and_link_exists(readme):
    missing = [t for t in images(readme) + [t for _, t in LINK.findall(read(readme))]
               if local(t) and not os.path.exists(resolve(readme, local(t)))]
    assert not missing, f"{readme} names files that do not exist: {missing}"


@pytest.mark.parametrize("readme", READMES)
def test_linked_functions_are_defined_where_the_link_points(readme):
    """A formula's function is one hop away: [`name`](file.py) means file.py defines name."""
    wrong = []
    for text, target in LINK.findall(read(readme)):
        name, path = CODE_NAME.match(text), local(target)
        if not name or not path or not path.endswith(".py") or name.group(1).endswith(".py"):
            continue
        leaf = name.group(1).split(".")[-1]
        source = open(resolve(readme, path), encoding="utf-8").read()
        if not re.search(rf"^\s*(def|class)\s+{leaf}\b|^{leaf}\s*[:=]", source, re.MULTILINE):
            wrong.append(f"{name.group(1)} -> {path}")
    assert not wrong, f"{readme} links names their files do not define: {wrong}"


@pytest.mark.parametrize("lesson", LESSONS)
def test_each_lesson_shows_its_gifs_and_study(lesson):
    """Its preset GIFs, and its study plot where it has a study."""
    shown = {os.path.relpath(resolve(f"lessons/{lesson}/README.md", t), ROOT)
             for t in images(f"lessons/{lesson}/README.md")}
    gifs = [p for p in shown if p.startswith(f"docs/{lesson}/") and p.endswith(".gif")]
    assert gifs, f"lessons/{lesson}/README.md shows none of its preset GIFs under docs/{lesson}/"
    if os.path.exists(os.path.join(ROOT, "lessons", lesson, "study.py")):
        assert f"docs/{lesson}/study.png" in shown, f"lessons/{lesson}/README.md does not show its study plot"


def test_the_pictures_stay_under_budget():
    sizes = {os.path.join(d, f): os.path.getsize(os.path.join(d, f))
             for d, _, files in os.walk(os.path.join(ROOT, "docs")) for f in files}
    total = sum(sizes.values())
    biggest = sorted(sizes, key=sizes.get)[-3:]
    assert total < DOCS_BUDGET, f"docs/ holds {total} bytes, budget {DOCS_BUDGET}; biggest: {biggest}"


@pytest.mark.parametrize("readme", READMES)
def test_no_readme_points_outside_the_repository(readme):
    assert "../shared" not in read(readme) and "shared/seed" not in read(readme)


def test_no_measurement_history_in_docs_or_sources():
    """The same as grep -rniE "this round|last round|EPYC|Xeon|load average|measured here"
    lessons sandbox README.md: figures live in `sandbox bench` and `sandbox report`."""
    found = []
    paths = ["README.md"] + [os.path.join(d, f) for top in ("lessons", "sandbox")
                             for d, dirs, files in os.walk(os.path.join(ROOT, top))
                             if "__pycache__" not in d for f in files]
    for path in paths:
        with open(os.path.join(ROOT, path), encoding="utf-8", errors="replace") as f:
            for number, line in enumerate(f, 1):
                if HISTORY.search(line):
                    found.append(f"{os.path.relpath(os.path.join(ROOT, path), ROOT)}:{number}: {line.strip()[:80]}")
    assert not found, "measurement history:\n" + "\n".join(found)


def test_the_pictures_are_not_ignored_by_git():
    """A picture on disk that .gitignore hides would pass the checks above here and be missing
    from every clone."""
    import shutil
    import subprocess
    if shutil.which("git") is None or not os.path.exists(os.path.join(ROOT, ".git")):
        pytest.skip("not a git checkout")
    pictures = sorted({os.path.relpath(resolve(r, local(t)), ROOT) for r in READMES for t in images(r) if local(t)})
    done = subprocess.run(["git", "check-ignore", "--no-index", *pictures], cwd=ROOT, capture_output=True, text=True)
    assert not done.stdout.strip(), f"ignored by .gitignore: {done.stdout.split()}"
