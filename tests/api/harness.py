"""Shared by the Python tests in this folder: a counting check, a free loopback port and the
summary line with the exit status. Import it from a test run as a script (its folder is on
sys.path): from harness import check, free_port, finish, recv_all, SLOWDOWN"""
import os
import socket
import sys

# How much slower than a normal build the code under test runs (CMake sets 10 for
# ThreadSanitizer); time bounds in the tests are multiplied by it.
SLOWDOWN = float(os.environ.get("EVTORQUE_TEST_SLOWDOWN", "1"))

counts = {"passed": 0, "failed": 0}


def check(cond, what):
    if cond:
        counts["passed"] += 1
    else:
        counts["failed"] += 1
        print("FAILED:", what)


def free_port():
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    p = s.getsockname()[1]
    s.close()
    return p


def recv_all(sock):
    """Everything the peer sends until it closes (or the connection fails); closes sock."""
    got = b""
    try:
        while True:
            chunk = sock.recv(65536)
            if not chunk:
                break
            got += chunk
    except OSError:
        pass
    sock.close()
    return got


def finish(label=""):
    print("%s%d passed, %d failed" % (label + ": " if label else "", counts["passed"], counts["failed"]))
    sys.exit(1 if counts["failed"] else 0)
