"""Typed parameters: declared once per lesson, used by validation, ``sandbox info``, ``--set k=v``
and the window's sliders.

A lesson lists its parameters as :class:`Param` objects; :func:`resolve` turns a preset plus
overrides into a validated :class:`Values` or raises :class:`~sandbox.ParamError` naming the
parameter, the value and what is allowed.
"""
import math
import numbers
from dataclasses import dataclass

import numpy as np

from .errors import ParamError

_KIND_WORDS = {bool: "true or false", int: "an integer", float: "a number", str: "a text"}


def _shown(value, limit=120):
    """repr(value), shortened so that a message stays one readable line."""
    from .atomic import short_repr
    return short_repr(value, limit)

_TRUE = ("1", "true", "yes", "on")
_FALSE = ("0", "false", "no", "off")


@dataclass(frozen=True)
class Param:
    """One parameter of a lesson.

    The type (bool, int, float or str) is that of ``default``. Numbers may have a range
    [low, high]; ``low_open``/``high_open`` make an end strict (``dt`` > 0). Strings have
    ``choices``, or are free text in the form that ``doc`` describes. ``interactive``
    parameters get a slider in ``sandbox play`` and may change while a scene runs; the others
    fix the scene's allocation and need a rebuild.
    """
    name: str
    default: object
    doc: str
    unit: str = ""
    low: float = None
    high: float = None
    low_open: bool = False
    high_open: bool = False
    choices: tuple = None
    interactive: bool = False

    @property
    def kind(self):
        return type(self.default)

    @property
    def free_text(self):
        """A string parameter without choices: its doc says what it may hold."""
        return self.kind is str and not self.choices

    def allowed(self):
        """What is allowed, in words: '(0, 0.1]', 'one of a, b', 'true or false'."""
        if self.kind is bool:
            return "true or false"
        if self.choices:
            return "one of " + ", ".join(self.choices)
        if self.free_text:
            return f"a text — {self.doc}"
        if self.low is None and self.high is None:
            return "any integer" if self.kind is int else "any finite number"
        lo = "-inf" if self.low is None else f"{self.low:g}"
        hi = "inf" if self.high is None else f"{self.high:g}"
        left = "(" if self.low_open or self.low is None else "["
        right = ")" if self.high_open or self.high is None else "]"
        return f"{left}{lo}, {hi}{right}"

    def parse(self, text):
        """The value of a ``--set`` string, typed; ParamError when it is not of the type."""
        text = text.strip()
        if self.kind is bool:
            if text.lower() in _TRUE:
                return True
            if text.lower() in _FALSE:
                return False
        elif self.kind is int:
            try:
                return int(text)
            except ValueError:
                pass
        elif self.kind is float:
            try:
                return float(text)
            except ValueError:
                pass
        else:
            return text
        raise ParamError(f"{self.name}={_shown(text)} is not {_KIND_WORDS[self.kind]}; allowed: {self.allowed()}")

    def check(self, value, lesson=""):
        """``value`` converted to the parameter's type, or ParamError. NumPy scalars count as the
        numbers (and booleans) they hold."""
        where = f" for lesson {lesson}" if lesson else ""
        bad = ParamError(f"{self.name}={_shown(value)}{where} is not allowed; allowed: {self.allowed()}"
                         + (f" ({self.unit})" if self.unit else ""))
        if isinstance(value, str) and self.kind is not str:
            value = self.parse(value)
        if self.kind is bool:
            if isinstance(value, np.bool_):
                value = bool(value)
            if not isinstance(value, bool):
                raise bad
            return value
        if self.kind is str:
            if not isinstance(value, str) or (self.choices and value not in self.choices):
                raise bad
            return value
        if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
            raise bad
        if not math.isfinite(value):
            raise bad
        if self.kind is int:
            if value != int(value):
                raise bad
            value = int(value)
        else:
            value = float(value)
        if self.low is not None and (value < self.low or (self.low_open and value == self.low)):
            raise bad
        if self.high is not None and (value > self.high or (self.high_open and value == self.high)):
            raise bad
        return value


class Values:
    """Validated parameter values, read as attributes (``p.dt``) or items (``p["dt"]``)."""

    def __init__(self, values):
        object.__setattr__(self, "_values", dict(values))

    def __getattr__(self, name):
        try:
            return self._values[name]
        except KeyError:
            raise AttributeError(name) from None

    def __getitem__(self, name):
        return self._values[name]

    def __setattr__(self, name, value):
        raise AttributeError("parameters are set through Scene.set_param, which validates them")

    def as_dict(self):
        return dict(self._values)

    def __repr__(self):
        return "Values(" + ", ".join(f"{k}={v!r}" for k, v in self._values.items()) + ")"


def resolve(params, presets, scene, overrides, lesson=""):
    """The validated values of preset ``scene`` with ``overrides`` applied on top.

    params: the lesson's Param list; presets: {name: {param: value}}.
    """
    if not isinstance(scene, str) or scene not in presets:
        raise ParamError(f"scene {_shown(scene)} is not a preset of lesson {lesson}; "
                         f"presets: {', '.join(presets)}")
    by_name = {p.name: p for p in params}
    for name in list(presets[scene]) + list(overrides):
        if name not in by_name:
            raise ParamError(f"unknown parameter {_shown(name)} for lesson {lesson}; "
                             f"parameters: {', '.join(by_name)}")
    merged = {p.name: p.default for p in params}
    merged.update(presets[scene])
    merged.update(overrides)
    return Values({name: by_name[name].check(value, lesson) for name, value in merged.items()})


def parse_assignments(params, assignments, lesson=""):
    """``["k=v", ...]`` from the command line as a typed dict; ParamError on a malformed item or
    on a parameter given twice."""
    by_name = {p.name: p for p in params}
    out = {}
    for item in assignments:
        name, sep, text = item.partition("=")
        name = name.strip()
        if not sep or not name:
            raise ParamError(f"--set {_shown(item)} is not of the form name=value")
        if name not in by_name:
            raise ParamError(f"unknown parameter {_shown(name)} for lesson {lesson}; "
                             f"parameters: {', '.join(by_name)}")
        value = by_name[name].parse(text)
        if name in out:
            raise ParamError(f"--set {name} is given twice ({_shown(out[name])} and {_shown(value)}); "
                             "give each parameter once")
        out[name] = value
    return out
