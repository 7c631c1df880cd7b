"""A virtual display (Xvfb) for the window tests: `display()` yields the DISPLAY of a private Xvfb server,
started for the test and stopped after it. Without Xvfb the test is skipped, except on CI (launch.require).

Xvfb picks a free display number itself and reports it on a pipe once it accepts connections (-displayfd),
so tests running at the same time (pytest-xdist workers) never share or race for a number."""
import contextlib
import os
import select
import shutil
import subprocess

from launch import require


def read_display_number(fd: int, server, timeout: float = 10.0) -> int:
    """The number Xvfb writes to fd (a line) when it is ready."""
    text = b""
    while not text.endswith(b"\n"):
        ready, _, _ = select.select([fd], [], [], timeout)
        chunk = os.read(fd, 64) if ready else b""
        if not chunk:
            raise RuntimeError(f"Xvfb reported no display number (exit code {server.poll()})")
        text += chunk
    return int(text)


@contextlib.contextmanager
def display(size="1280x1024x24"):
    require(shutil.which("Xvfb") is not None, "Xvfb is not installed (apt-get install xvfb)")
    read_end, write_end = os.pipe()
    # -noreset: Xvfb otherwise resets when its last client leaves, and refuses connections meanwhile (a
    # window reopened at once, as the 3D window does on a restart, then fails to open the display)
    server = subprocess.Popen(["Xvfb", "-displayfd", str(write_end), "-screen", "0", size, "-nolisten", "tcp",
                               "-noreset"], pass_fds=(write_end,), stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL)
    os.close(write_end)
    try:
        yield f":{read_display_number(read_end, server)}"
    finally:
        os.close(read_end)
        server.terminate()
        server.wait(timeout=10)
