"""Jupyter: a scene shows its current frame, a rendered recording its GIF, ``sandbox.sliders`` the
window's sliders; demos/notebook.ipynb runs headless in a kernel of its own (nbclient), skipped
where nbclient, nbformat or ipykernel are missing (the ``dev`` extra has them)."""
import base64
import io
import os
import re

import numpy as np
import pytest
from PIL import Image

import sandbox
from helpers import REPO
from sandbox.canvas import Canvas
from sandbox.errors import ParamError
from sandbox.notebook import FRAME_SIZE

GIF_DATA = re.compile(r'src="data:image/gif;base64,([A-Za-z0-9+/=]+)"')


def png_pixels(data):
    return np.asarray(Image.open(io.BytesIO(data)).convert("RGB"))


def test_a_scene_shows_its_current_frame():
    scene = sandbox.load("particles", scene="projectile")
    launch = png_pixels(scene._repr_png_())
    xmin, ymin, xmax, ymax = scene.view
    canvas = Canvas((FRAME_SIZE, round(FRAME_SIZE * (ymax - ymin) / (xmax - xmin))), scene.view)
    scene.draw(canvas)
    assert np.array_equal(launch, canvas.to_numpy())   # the off-screen canvas's frame, as it is
    scene.run(10)
    assert not np.array_equal(png_pixels(scene._repr_png_()), launch)  # the current one


def test_render_returns_a_recording_that_shows_its_gif(tmp_path):
    scene = sandbox.load("particles", scene="projectile")
    rec = sandbox.render(scene, str(tmp_path / "run.gif"), frames=3, size=32)
    assert len(rec) == 4 and rec["time"][-1] == pytest.approx(3 / 30)   # what it returned before
    embedded = GIF_DATA.search(rec._repr_html_()).group(1)
    assert base64.b64decode(embedded) == (tmp_path / "run.gif").read_bytes()
    assert scene.run(1)._repr_html_() is None   # a plain run has no GIF: Jupyter shows the text


def test_sliders_move_the_interactive_parameters():
    pytest.importorskip("ipywidgets")
    scene = sandbox.load("particles", scene="projectile")
    box = sandbox.sliders(scene)
    *controls, message = box.children
    interactive = [p.name for p in scene.PARAMS if p.interactive]
    assert [c.description.split(" ")[0] for c in controls] == interactive
    gravity = controls[interactive.index("gravity")]
    gravity.value = 2.5
    assert scene.p.gravity == 2.5
    # A value the scene refuses is shown and undone.
    refusal = ParamError("gravity=3 is refused here")
    scene.set_param = lambda name, value: (_ for _ in ()).throw(refusal)
    gravity.value = 3.0
    assert gravity.value == 2.5 and scene.p.gravity == 2.5
    assert "refused here" in message.value


def test_the_example_notebook_runs_headless(tmp_path, monkeypatch):
    nbclient = pytest.importorskip("nbclient")
    nbformat = pytest.importorskip("nbformat")
    pytest.importorskip("ipykernel")
    pytest.importorskip("ipywidgets")
    notebook = nbformat.read(os.path.join(REPO, "demos", "notebook.ipynb"), as_version=4)
    # The kernel is a fresh process in tmp_path (the GIF lands there) that imports this checkout.
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join(filter(None, [REPO, os.environ.get("PYTHONPATH")])))
    monkeypatch.setenv("MPLBACKEND", "module://matplotlib_inline.backend_inline")
    nbclient.NotebookClient(notebook, timeout=120, kernel_name="python3",
                            resources={"metadata": {"path": str(tmp_path)}}).execute()
    data = {cell.id: [out.get("data", {}) for out in cell.outputs]
            for cell in notebook.cells if cell.cell_type == "code"}

    def one(cell, mime):
        found = [d[mime] for d in data[cell] if mime in d]
        assert len(found) == 1, f"cell {cell}: {[list(d) for d in data[cell]]}"
        return found[0]

    launch = png_pixels(base64.b64decode(one("launch", "image/png")))
    later = png_pixels(base64.b64decode(one("one-second", "image/png")))
    assert launch.shape[1] == FRAME_SIZE and not np.array_equal(launch, later)
    gif = base64.b64decode(GIF_DATA.search(one("gif", "text/html")).group(1))
    assert gif == (tmp_path / "projectile.gif").read_bytes()
    movie = Image.open(io.BytesIO(gif))
    assert movie.size == (192, 192) and movie.n_frames == 45
    plot = png_pixels(base64.b64decode(one("energy-plot", "image/png")))
    assert plot.std() > 0
    widget = one("sliders", "application/vnd.jupyter.widget-view+json")
    assert widget["model_id"]
