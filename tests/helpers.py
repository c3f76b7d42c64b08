"""Helpers shared by the tests."""
import hashlib
import json
import os
import subprocess
import sys

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

_DIGEST_SCRIPT = r"""
import hashlib, json, sys
import numpy as np
import sandbox
lesson, scene, overrides, frames, threads, precision = json.loads(sys.argv[1])
sandbox.init(precision=precision, threads=threads)
s = sandbox.load(lesson, scene, **overrides)
s.run(frames)
h = hashlib.sha256()
for k, v in sorted(s.state().items()):
    h.update(k.encode()); h.update(np.ascontiguousarray(v).tobytes())
print(h.hexdigest())
"""


def state_digest(lesson, scene="default", overrides=None, frames=10, threads=None, precision="f64"):
    """SHA-256 of the state after ``frames`` frames, computed in a fresh process (one Taichi
    runtime per process, so this is how a thread count is chosen)."""
    arg = json.dumps([lesson, scene, overrides or {}, frames, threads, precision])
    out = subprocess.run([sys.executable, "-c", _DIGEST_SCRIPT, arg], capture_output=True, text=True,
                         cwd=REPO, timeout=300)
    assert out.returncode == 0, out.stderr
    return out.stdout.strip().splitlines()[-1]


def run_cli(*args, cwd=None, timeout=300, env=None):
    """Run ``sandbox ARGS...`` in a subprocess; returns the CompletedProcess (text)."""
    full_env = dict(os.environ, **(env or {}))
    return subprocess.run([sys.executable, "-m", "sandbox.cli", *map(str, args)], capture_output=True,
                          text=True, cwd=cwd or REPO, timeout=timeout, env=full_env)


def numerical_gradient(energy, x, eps=1e-6):
    """Central-difference gradient of ``energy(x)`` (x a float64 array of any shape)."""
    import numpy as np
    x = np.array(x, dtype=np.float64)
    grad = np.zeros_like(x)
    flat, g = x.reshape(-1), grad.reshape(-1)
    for i in range(flat.size):
        old = flat[i]
        flat[i] = old + eps
        e_plus = energy(x)
        flat[i] = old - eps
        e_minus = energy(x)
        flat[i] = old
        g[i] = (e_plus - e_minus) / (2 * eps)
    return grad


def digest_of(arrays):
    h = hashlib.sha256()
    for k, v in sorted(arrays.items()):
        h.update(k.encode())
        h.update(v.tobytes())
    return h.hexdigest()
