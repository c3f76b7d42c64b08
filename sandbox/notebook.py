"""Jupyter: a scene shows its current frame, a rendered recording its GIF, and :func:`sliders` gives
the window's sliders as ipywidgets (the optional extra ``notebook``).

    scene = sandbox.load("particles", scene="projectile")
    scene                                      # the current frame, drawn off-screen (PNG)
    sandbox.render(scene, "run.gif", frames=60, size=256)   # the GIF, inline
    sandbox.sliders(scene)                     # one widget per interactive parameter

Jupyter asks an object for ``_repr_png_`` / ``_repr_html_``; :class:`sandbox.Scene` and
:class:`sandbox.recording.Recording` answer with :func:`frame_png` and :func:`gif_html`. Only
:func:`sliders` needs ipywidgets, imported there, so the rest works without the extra.
"""
import base64
import html
import io
import os

from .errors import ParamError

FRAME_SIZE = 384  # width of a scene's picture in a notebook, pixels


def frame_png(scene, size=FRAME_SIZE):
    """The scene's current frame as PNG bytes, ``size`` pixels wide (the height follows its view)."""
    from PIL import Image

    from .canvas import Canvas

    xmin, ymin, xmax, ymax = scene.view
    canvas = Canvas((size, max(1, round(size * (ymax - ymin) / (xmax - xmin)))), scene.view)
    scene.draw(canvas)
    out = io.BytesIO()
    Image.fromarray(canvas.to_numpy()).save(out, format="PNG")
    return out.getvalue()


def gif_html(path, title=""):
    """An ``<img>`` holding the GIF at ``path`` as base64 (a notebook keeps it when the file goes);
    None when there is no file, so Jupyter shows the plain text instead."""
    if path is None or not os.path.isfile(path):
        return None
    with open(path, "rb") as f:
        data = base64.b64encode(f.read()).decode("ascii")
    alt = html.escape(title or os.path.basename(path), quote=True)
    return f'<img src="data:image/gif;base64,{data}" alt="{alt}"/>'


def sliders(scene):
    """ipywidgets for ``scene``'s interactive parameters, as in the window: each moves its parameter
    through ``scene.set_param`` (a refused value is shown and undone). Returns an ipywidgets VBox.

    Numbers get a slider over the window's range (see :func:`sandbox.window.slider_range`), bools
    a checkbox, parameters with choices a drop-down. Needs the extra: pip install '.[notebook]'.
    """
    try:
        import ipywidgets as widgets
    except ImportError:
        raise ImportError("sandbox.sliders needs ipywidgets: pip install 'deformable-sandbox[notebook]'") from None
    from .window import slider_range

    message = widgets.HTML()
    controls = []
    for param in scene.PARAMS:
        if not param.interactive:
            continue
        value = scene.p[param.name]
        label = param.name + (f" ({param.unit})" if param.unit else "")
        style = {"description_width": "initial"}
        if param.choices:
            control = widgets.Dropdown(options=list(param.choices), value=value, description=label, style=style)
        elif param.kind is bool:
            control = widgets.Checkbox(value=value, description=label, style=style)
        else:
            low, high, step = slider_range(param, value)
            kind = widgets.IntSlider if param.kind is int else widgets.FloatSlider
            extra = {} if param.kind is int else {"readout_format": ".4g"}
            control = kind(value=value, min=low, max=high, step=step, description=label,
                           style=style, continuous_update=False, **extra)
        control.observe(_setter(scene, param.name, control, message), names="value")
        controls.append(control)
    return widgets.VBox(controls + [message])


def _setter(scene, name, control, message):
    def on_change(change):
        if change["new"] == scene.p[name]:
            return  # the undo below, or no change: the message stays
        try:
            scene.set_param(name, change["new"])
            message.value = ""
        except ParamError as e:
            message.value = f'<span style="color:#b00020">{html.escape(str(e))}</span>'
            control.value = scene.p[name]
    return on_change
