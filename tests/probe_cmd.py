"""Test-only command line (``python -m tests.probe_cmd MODE [CODE]``) that prints what its
process sees, for tests/test_cli_runner.py to compare a forked run with a real one."""

from __future__ import annotations

import atexit
import json
import multiprocessing
import os
import sys
import time

if __name__ == "__main__":
    mode = sys.argv[1]
    seen = {
        "argv": sys.argv[1:],
        "cwd": os.getcwd(),
        "probe": os.environ.get("NMB_PROBE"),
        "start_method": multiprocessing.get_start_method(),  # what a worker pool here costs
    }
    print(json.dumps(seen), flush=True)
    print("to stderr", file=sys.stderr)
    if mode == "raise":
        raise ValueError("boom")
    if mode == "kill":
        os.kill(os.getpid(), 9)
    if mode == "atexit":
        atexit.register(print, "at exit")
    if mode == "slow":
        time.sleep(2)
        print("later", flush=True)
    sys.exit(int(sys.argv[2]) if len(sys.argv) > 2 else 0)
