"""Taichi start-up: one runtime per process, chosen once.

``ti.init`` twice in one process makes existing fields unusable, so :func:`init` is idempotent for
the same settings and refuses different ones with :class:`RuntimeConflict`.
"""
import contextlib
import io
import numbers
import os
import subprocess
import sys
import warnings

os.environ.setdefault("ENABLE_TAICHI_HEADER_PRINT", "False")
os.environ.setdefault("TI_SKIP_VERSION_CHECK", "ON")

import taichi as ti  # noqa: E402

from .errors import ParamError, RuntimeConflict  # noqa: E402

ARCHS = ("cpu", "gpu")
PRECISIONS = ("f32", "f64")
MAX_SEED = 2**31 - 1   # Taichi's random_seed is a 32-bit signed integer
MAX_THREADS = 1024

# Which GPU backend works here, tried in a child process: Taichi's own search (ti.gpu) ends in an
# OpenGL probe that can crash the process on a machine without a GPU or display.
_GPU_PROBE = """
import os
os.environ["ENABLE_TAICHI_HEADER_PRINT"] = "False"
import taichi as ti
from taichi.lang.misc import is_arch_supported
for name in ("cuda", "vulkan", "metal"):
    arch = getattr(ti, name)
    try:
        if not is_arch_supported(arch):
            continue
        ti.init(arch=arch, log_level=ti.ERROR)
    except Exception:
        continue
    if ti.lang.impl.current_cfg().arch == arch:
        print(name, flush=True)
        break
    ti.reset()
"""

_settings = None


def cache_dir():
    """The folder of Taichi's offline kernel cache: the user's cache folder, overridable."""
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return os.environ.get("SANDBOX_KERNEL_CACHE", os.path.join(base, "taichi-sandbox"))


def check_settings(arch="cpu", precision="f64", seed=0, threads=None):
    """ParamError, one line, unless the settings are allowed; returns (seed, threads) as ints."""
    if arch not in ARCHS:
        raise ParamError(f"arch={arch!r} is not allowed; choose one of {', '.join(ARCHS)}")
    if precision not in PRECISIONS:
        raise ParamError(f"precision={precision!r} is not allowed; choose one of {', '.join(PRECISIONS)}")
    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral) or not 0 <= seed <= MAX_SEED:
        raise ParamError(f"seed={seed!r} is not allowed; give an integer in [0, {MAX_SEED}]")
    seed = int(seed)
    if threads is not None and (isinstance(threads, bool) or not isinstance(threads, numbers.Integral)
                                or not 1 <= threads <= MAX_THREADS):
        raise ParamError(f"threads={threads!r} is not allowed; give an integer in [1, {MAX_THREADS}] "
                         "or None for all cores")
    threads = None if threads is None else int(threads)
    return seed, threads


def init(arch="cpu", precision="f64", seed=0, threads=None):
    """Start the Taichi runtime once per process.

    arch: "cpu" or "gpu" (falls back to the CPU with one warning where no GPU is found).
    precision: "f32" or "f64", the type of every ``float`` in the kernels.
    seed: seeds Taichi's ``ti.random`` and every lesson's NumPy generator.
    threads: CPU threads for parallel loops; None uses all cores.
    Returns the settings in force as a dict.
    """
    global _settings
    seed, threads = check_settings(arch, precision, seed, threads)
    wanted = dict(arch=arch, precision=precision, seed=seed, threads=threads)
    if _settings is not None:
        asked = {k: v for k, v in wanted.items() if k != "actual_arch"}
        held = {k: _settings[k] for k in asked}
        if asked != held:
            diff = ", ".join(f"{k}={asked[k]!r} (running: {held[k]!r})" for k in asked if asked[k] != held[k])
            raise RuntimeConflict(
                f"sandbox.init was already called with other settings: {diff}; "
                "one Taichi runtime per process, so start a new process for other settings")
        return dict(_settings)
    kwargs = dict(
        default_fp=ti.f64 if precision == "f64" else ti.f32,
        default_ip=ti.i32,
        random_seed=seed,
        offline_cache=True,
        offline_cache_file_path=cache_dir(),
        log_level=ti.ERROR,
        # Taichi's own IR optimisation passes are much of a cold compile's cost; LLVM still
        # optimises every kernel afterwards (sandbox bench shows the kernels' speed).
        advanced_optimization=False,
    )
    if threads is not None:
        kwargs["cpu_max_num_threads"] = threads
    gpu = find_gpu() if arch == "gpu" else None
    with contextlib.redirect_stdout(io.StringIO()):  # ti.init prints "Starting on arch=..."
        ti.init(arch=getattr(ti, gpu) if gpu else ti.cpu, **kwargs)
    from . import types  # vec2 & co. taken by modules imported before init follow its precision
    types.settle(kwargs["default_fp"])
    actual = "cpu" if ti.lang.impl.current_cfg().arch in (ti.x64, ti.arm64) else "gpu"
    if arch == "gpu" and actual == "cpu":
        warnings.warn("no GPU found (tried CUDA, Vulkan and Metal), running on the CPU",
                      RuntimeWarning, stacklevel=2)
    _settings = dict(wanted, actual_arch=actual)
    return dict(_settings)


def find_gpu(timeout=120):
    """The first of "cuda", "vulkan" and "metal" that Taichi can start here, or None; tried in a
    child process, so that a backend that crashes while it is probed cannot take this one along."""
    try:
        done = subprocess.run([sys.executable, "-c", _GPU_PROBE], capture_output=True, text=True,
                              timeout=timeout)
    except (OSError, subprocess.TimeoutExpired):
        return None
    found = done.stdout.split()
    return found[0] if found and found[0] in ("cuda", "vulkan", "metal") else None


def settings():
    """The settings in force, or None before :func:`init`."""
    return dict(_settings) if _settings is not None else None


def ensure_init():
    """Start the runtime with the demo defaults (f32 on the CPU) unless somebody already has.
    Called when the first scene is made or loaded, not when a lesson is imported: a script may
    import lessons (e.g. ``lessons.springs.network``) and then call :func:`init` with its own settings."""
    if _settings is None:
        init(arch="cpu", precision="f32")
    return settings()


def float_dtype():
    """The Taichi type that ``float`` means in kernels of this process."""
    ensure_init()
    return ti.f64 if _settings["precision"] == "f64" else ti.f32


def np_float():
    """The NumPy dtype matching :func:`float_dtype`."""
    import numpy as np
    ensure_init()
    return np.float64 if _settings["precision"] == "f64" else np.float32
