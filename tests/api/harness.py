"""Shared by the Python tests in this folder: a counting check, a free loopback port and the
summary line with the exit status. Import it from a test run as a script (its folder is on
sys.path): from harness import check, free_port, finish"""
import socket
import sys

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


def finish(label=""):
    print("%s%d passed, %d failed" % (label + ": " if label else "", counts["passed"], counts["failed"]))
    sys.exit(1 if counts["failed"] else 0)
