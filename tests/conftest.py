"""One Taichi runtime for the whole session: CPU, f64 (tests assert physics to tight tolerances)."""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import sandbox  # noqa: E402

sandbox.init(arch="cpu", precision="f64", seed=0)
