"""pytest glue for the API tests: every test function's checks (harness.check) are soft, so a
test reports all that failed in it; a test with a failed check fails by name and the others
still run. The binaries and the project root come in the environment (CMakeLists.txt)."""
import os
import shutil
import sys
import tempfile

import pytest

# every temporary folder of a run (the tests' own, the daemons' databases) inside one, removed
# when the session ends: nothing is left in the system's temporary folder
SESSION_TMP = tempfile.mkdtemp(prefix="evtorque-tests-")
tempfile.tempdir = SESSION_TMP

sys.path.insert(0, os.path.dirname(__file__))
import harness  # noqa: E402


def pytest_sessionfinish(session, exitstatus):
    tempfile.tempdir = None
    shutil.rmtree(SESSION_TMP, ignore_errors=True)


@pytest.hookimpl(hookwrapper=True)
def pytest_pyfunc_call(pyfuncitem):
    """Run the test function, then fail it if any of its checks failed."""
    harness.failures.clear()
    outcome = yield
    if outcome.excinfo is None and harness.failures:
        pytest.fail("%d checks failed:\n  %s" % (len(harness.failures), "\n  ".join(harness.failures)),
                    pytrace=False)
