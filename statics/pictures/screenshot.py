"""Headless screenshots: an HTML page rendered to PNG by chromium, with no network.

The page is opened from its file in a fresh browser profile and every host
name resolves to nothing, so the picture shows only what the file itself
holds. The browser renders in software (swiftshader) and in virtual time:
5 s of page time before the shot (much shorter budgets can hang chromium).
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import tempfile
import time

from statics.exceptions import BrowserNotFoundError, InvalidValueError, RenderError
from statics.validation import as_int, input_file, output_path


def screenshot(
    html_path: str | os.PathLike,
    png_path: str | os.PathLike,
    size: tuple[int, int] = (1024, 768),
    timeout_s: float = 120.0,
    browser: str = "chromium",
) -> float:
    """Render an HTML file to PNG with headless chromium, offline; return the time taken [s].

    Network access is cut (every host name resolves to nothing), so the
    picture shows only what the file itself holds.

    Raises:
        BrowserNotFoundError: ``browser`` is not installed.
        InvalidValueError: no such HTML file, or a size that is not two positive integers.
        RenderError: the browser failed, timed out or wrote no PNG.
    """
    executable = shutil.which(browser)
    if executable is None:
        raise BrowserNotFoundError(browser)
    html_path = input_file("html_path", html_path).resolve()
    if not isinstance(size, (tuple, list)) or len(size) != 2:
        raise InvalidValueError("size", size, "(width, height) in pixels, positive integers")
    width, height = (as_int("size", s, 1, 16384) for s in size)
    png_path = output_path("png_path", png_path).resolve()
    png_path.unlink(missing_ok=True)
    with tempfile.TemporaryDirectory(prefix="statics-chromium-") as profile:
        command = [
            executable,
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            f"--user-data-dir={profile}",
            f"--window-size={width},{height}",
            "--virtual-time-budget=5000",
            "--enable-unsafe-swiftshader",
            "--host-resolver-rules=MAP * ~NOTFOUND",
            f"--screenshot={png_path}",
            html_path.as_uri(),
        ]
        start = time.perf_counter()
        process = subprocess.Popen(
            command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True
        )
        try:
            _, stderr = process.communicate(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            os.killpg(process.pid, signal.SIGKILL)
            process.communicate()
            raise RenderError(f"{browser} took over {timeout_s} s to render {html_path}") from None
        elapsed = time.perf_counter() - start
    if process.returncode != 0 or not png_path.is_file():
        tail = stderr.decode(errors="replace")[-2000:]
        raise RenderError(f"{browser} exited with {process.returncode}, no {png_path}:\n{tail}")
    return elapsed
