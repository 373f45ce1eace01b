"""A virtual X display for the MuJoCo viewer where no desktop is at hand (tests, benchmarks, the
README's screenshot): Debian's Xvfb on a free display number, unix socket only (``-nolisten
tcp``: nothing listens on the network), and screenshots of it through Pillow's X grab."""

from __future__ import annotations

import os
import select
import shutil
import subprocess
import time
from collections.abc import Iterator
from contextlib import contextmanager

XVFB_MISSING = "no Xvfb binary on PATH (Debian's package xvfb: apt-get install xvfb)"


def xvfb_problem() -> str:
    """Why no virtual display can start here ('' when one can)."""
    return "" if shutil.which("Xvfb") else XVFB_MISSING


@contextmanager
def virtual_display(width: int = 1280, height: int = 720, timeout: float = 10.0) -> Iterator[str]:
    """Start Xvfb and yield its display name (":N") once it accepts clients; stop it on exit.

    Readiness is Xvfb's own word: with ``-displayfd`` it writes the display number it chose to
    the pipe once it is listening, so there is no guessing a free number or sleeping."""
    xvfb = shutil.which("Xvfb")
    if xvfb is None:
        raise FileNotFoundError(XVFB_MISSING)
    r, w = os.pipe()
    cmd = [xvfb, "-displayfd", str(w), "-screen", "0", f"{width}x{height}x24", "-nolisten", "tcp"]
    proc = subprocess.Popen(cmd, pass_fds=(w,), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    os.close(w)
    try:
        number = _read_display_number(r, proc, timeout)
        yield f":{number}"
    finally:
        os.close(r)
        proc.terminate()
        try:
            proc.wait(timeout=5)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


@contextmanager
def any_display() -> Iterator[str]:
    """The desktop's display (DISPLAY) if there is one, else a virtual_display() for the block."""
    if os.environ.get("DISPLAY"):
        yield os.environ["DISPLAY"]
        return
    with virtual_display() as display:
        yield display


def _read_display_number(fd: int, proc: subprocess.Popen, timeout: float) -> int:
    deadline = time.monotonic() + timeout
    text = b""
    while not text.endswith(b"\n"):
        left = deadline - time.monotonic()
        if proc.poll() is not None:
            err = proc.stderr.read().decode(errors="replace").strip() if proc.stderr else ""
            raise RuntimeError(f"Xvfb exited with status {proc.returncode} before it was ready: {err[-500:]}")
        if left <= 0:
            raise TimeoutError(f"Xvfb did not report a display within {timeout:.0f} s")
        ready, _, _ = select.select([fd], [], [], min(left, 0.2))
        if ready:
            chunk = os.read(fd, 64)
            if not chunk:  # closed without a number: the poll above reports why
                continue
            text += chunk
    return int(text.strip())


def screenshot(display: str):
    """The whole screen of X display ``display`` as a Pillow RGB image."""
    from PIL import ImageGrab

    return ImageGrab.grab(xdisplay=display).convert("RGB")
