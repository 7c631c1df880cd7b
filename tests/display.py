"""A virtual display (Xvfb) for the window tests: `display()` yields the DISPLAY of a private Xvfb server,
started for the test and stopped after it. Without Xvfb the test is skipped, except on CI (CI set), where
.ci/run installs it and a missing one is a failure."""
import contextlib
import os
import shutil
import subprocess
import time

import pytest


def free_display_number() -> int:
    for n in range(90, 190):
        if not os.path.exists(f"/tmp/.X11-unix/X{n}") and not os.path.exists(f"/tmp/.X{n}-lock"):
            return n
    raise RuntimeError("no free X display number in :90-:189")


@contextlib.contextmanager
def display(size="1280x1024x24"):
    if shutil.which("Xvfb") is None:
        if os.environ.get("CI"):
            pytest.fail("Xvfb is missing on CI (.ci/run installs the xvfb package)")
        pytest.skip("Xvfb is not installed (apt-get install xvfb)")
    n = free_display_number()
    server = subprocess.Popen(["Xvfb", f":{n}", "-screen", "0", size, "-nolisten", "tcp"],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        for _ in range(100):
            if os.path.exists(f"/tmp/.X11-unix/X{n}"):
                break
            time.sleep(0.05)
        yield f":{n}"
    finally:
        server.terminate()
        server.wait(timeout=10)
