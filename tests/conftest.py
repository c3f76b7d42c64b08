"""One Taichi runtime for the whole session: CPU, f64 (tests assert physics to tight tolerances).

The suite's budget (DESIGN.md, "Tests"): the whole run within 5 minutes on a 2-core machine with
an empty kernel cache, no single test over 20 s. The end of every run lists the 15 slowest tests
and warns, without failing, when either budget is exceeded: machines differ 2-3x in speed, so a
timed failure would block good work on a slow one.

``SANDBOX_TEST_ARCH=gpu`` runs the tests on the GPU (falling back to the CPU with a warning where
there is none); tests that only make sense on the CPU (thread counts, bit-identical determinism,
the window) skip themselves there.
"""
import os
import resource
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import pytest  # noqa: E402

import sandbox  # noqa: E402

TEST_ARCH = os.environ.get("SANDBOX_TEST_ARCH", "cpu")
SUITE_BUDGET_S = 300.0
TEST_BUDGET_S = 20.0

sandbox.init(arch=TEST_ARCH, precision="f64", seed=0)

_started = time.perf_counter()
_durations = {}
_cpu = {}


def _cpu_seconds():
    """CPU seconds of this process, of the children it has waited for (fresh CLI processes, the
    grader's workers) and of the long-lived CLI processes (tests/helpers.py): what a test costs
    on a shared machine, where its wall time also counts everyone else's work."""
    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    total = time.process_time() + children.ru_utime + children.ru_stime
    from helpers import cli_servers_cpu_seconds
    return total + cli_servers_cpu_seconds()


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_setup(item):
    start = _cpu_seconds()
    yield
    item.user_properties.append(("cpu_s", _cpu_seconds() - start))


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_call(item):
    start = _cpu_seconds()
    yield
    item.user_properties.append(("cpu_s", _cpu_seconds() - start))


def pytest_configure(config):
    config.addinivalue_line("markers", "cpu_only: the test is about the CPU backend (skipped with SANDBOX_TEST_ARCH=gpu)")
    config.addinivalue_line("markers", "regression: pins a measured value rather than a physics oracle")


def pytest_collection_modifyitems(config, items):
    if TEST_ARCH != "cpu":
        skip = pytest.mark.skip(reason="about the CPU backend; SANDBOX_TEST_ARCH=gpu")
        for item in items:
            if "cpu_only" in item.keywords:
                item.add_marker(skip)


def pytest_runtest_logreport(report):
    # Setup counts too: a module fixture's cost falls on the first test that uses it.
    if report.when in ("setup", "call"):
        _durations[report.nodeid] = _durations.get(report.nodeid, 0.0) + report.duration
        _cpu[report.nodeid] = sum(value for key, value in report.user_properties if key == "cpu_s")


def pytest_terminal_summary(terminalreporter):
    if hasattr(terminalreporter.config, "workerinput"):
        return  # an xdist worker: the controller reports
    wall = time.perf_counter() - _started
    slowest = sorted(_durations.items(), key=lambda kv: -kv[1])[:15]
    write = terminalreporter.write_line
    terminalreporter.section("the 15 slowest tests (setup + call: wall time, CPU time)")
    for nodeid, seconds in slowest:
        write(f"{seconds:7.1f} s {_cpu.get(nodeid, 0.0):7.1f} s cpu  {nodeid}")
    if os.environ.get("SANDBOX_TEST_TIMES"):  # every test's figures, for planning the budget
        with open(os.environ["SANDBOX_TEST_TIMES"], "w") as f:
            for nodeid, seconds in sorted(_durations.items(), key=lambda kv: -_cpu.get(kv[0], 0.0)):
                f.write(f"{seconds:.2f}\t{_cpu.get(nodeid, 0.0):.2f}\t{nodeid}\n")
    write(f"CPU time of all tests: {sum(_cpu.values()):.0f} s")
    over = [(n, s) for n, s in _durations.items() if s > TEST_BUDGET_S]
    for nodeid, seconds in sorted(over, key=lambda kv: -kv[1]):
        write(f"WARNING: {nodeid} took {seconds:.1f} s, over the {TEST_BUDGET_S:.0f} s budget of one test")
    if wall > SUITE_BUDGET_S:
        write(f"WARNING: the suite took {wall:.0f} s, over its budget of {SUITE_BUDGET_S:.0f} s")
