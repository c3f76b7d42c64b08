#!/usr/bin/env bash
# The GPU check, in one call: the physics tests that make sense on a GPU, run on it, then every
# lesson's quick bench on it; about 4 minutes; everything it prints also goes to one file.
#
#   demos/gpu_check.sh [--arch gpu|cpu] [--out gpu_check.txt]
#
# It needs a Python (PYTHON, default python3) that imports taichi, numpy, imageio, pillow and
# pytest; matplotlib and scipy are optional (the tests that use them skip or run). A GPU machine
# may have no network: install the Taichi wheel there from a file beforehand, e.g.
#   python3 -m pip install --no-index --no-deps --target /tmp/site taichi-*.whl && export PYTHONPATH=/tmp/site
# `--arch cpu` runs the same check on the CPU, to try the script where no GPU is at hand.
set -uo pipefail
arch=gpu
out=gpu_check.txt
while [ $# -gt 0 ]; do
  case "$1" in
    --arch) arch=${2:-}; shift 2 ;;
    --out) out=${2:-}; shift 2 ;;
    *) echo "usage: demos/gpu_check.sh [--arch gpu|cpu] [--out FILE]" >&2; exit 2 ;;
  esac
done
case "$arch" in gpu|cpu) ;; *) echo "gpu_check: --arch must be gpu or cpu, not '$arch'" >&2; exit 2 ;; esac
out=$(realpath -m "$out")
cd "$(dirname "$0")/.."
export PYTHONPATH="$PWD${PYTHONPATH:+:$PYTHONPATH}"
export SANDBOX_KERNEL_CACHE="${SANDBOX_KERNEL_CACHE:-$(mktemp -d)/kernels}"
py=${PYTHON:-python3}
# Tests about CPU threads and bit-identical runs across them mean nothing on a GPU.
physics_tests="tests/test_particles.py tests/test_springs.py tests/test_cg.py tests/test_fem.py"
{
  echo "# gpu_check --arch $arch, $(date -u '+%Y-%m-%d %H:%M UTC')"
  "$py" -c "import sandbox; print('runtime:', sandbox.init(arch='$arch'))" || exit 1
  nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader 2>/dev/null
  echo "## tests (SANDBOX_TEST_ARCH=$arch)"
  start=$(date +%s)
  SANDBOX_TEST_ARCH=$arch timeout 120 "$py" -m pytest -q -p no:cacheprovider -o addopts="" \
    -k "not determinis and not thread and not identical" $physics_tests 2>&1 | tail -n 25
  [ "${PIPESTATUS[0]}" = 124 ] && echo "tests stopped at their 120 s limit"
  echo "tests took $(( $(date +%s) - start )) s"
  echo "## sandbox bench --quick --arch $arch"
  for lesson in core springs fem3d; do
    timeout 40 "$py" -m sandbox.cli bench "$lesson" --quick --arch "$arch" 2>&1 | grep -v '^machine:' \
      || echo "bench $lesson: stopped or failed (exit $?)"
  done
  "$py" -c "import sandbox.bench as b, sandbox; sandbox.init(arch='$arch'); print('machine:', b.machine())"
} 2>&1 | tee "$out"
