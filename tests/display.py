"""A virtual display (Xvfb) for the window tests: `display()` yields the DISPLAY of a private Xvfb server,
started for the test and stopped after it. Without Xvfb the test is skipped, except on CI (launch.require)."""
import contextlib
import os
import shutil
import socket
import subprocess
import time

from launch import require


def free_display_number() -> int:
    for n in range(90, 190):
        if not os.path.exists(f"/tmp/.X11-unix/X{n}") and not os.path.exists(f"/tmp/.X{n}-lock"):
            return n
    raise RuntimeError("no free X display number in :90-:189")


def wait_until_accepting(path: str, server, timeout: float = 10.0):
    """Until the server accepts a connection on its socket (the file appears before it listens)."""
    end = time.monotonic() + timeout
    while time.monotonic() < end and server.poll() is None:
        with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as probe:
            try:
                probe.connect(path)
                return
            except OSError:
                time.sleep(0.05)
    raise RuntimeError(f"Xvfb did not accept connections on {path} (exit code {server.poll()})")


@contextlib.contextmanager
def display(size="1280x1024x24"):
    require(shutil.which("Xvfb") is not None, "Xvfb is not installed (apt-get install xvfb)")
    n = free_display_number()
    # -noreset: Xvfb otherwise resets when its last client leaves, and refuses connections meanwhile (a
    # window reopened at once, as the 3D window does on a restart, then fails to open the display)
    server = subprocess.Popen(["Xvfb", f":{n}", "-screen", "0", size, "-nolisten", "tcp", "-noreset"],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        wait_until_accepting(f"/tmp/.X11-unix/X{n}", server)
        yield f":{n}"
    finally:
        server.terminate()
        server.wait(timeout=10)
