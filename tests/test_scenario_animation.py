"""The 3-D animation page of the shipped reach scenario opens offline in headless Chromium and shows the robot.

Chromium is Debian's ``chromium`` package (``.ci/run`` installs it). Without it the test is skipped,
except under CI (environment variable ``CI`` set), where it fails.
"""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from kinesynth.cli import main
from kinesynth.scenario.animation import BACKGROUND

ROOT = Path(__file__).resolve().parents[1]
WIDTH, HEIGHT = 800, 600
#: a pixel differs from the background when a channel differs by more than this (0-255)
DIFFERENT = 40


def chromium() -> str:
    found = shutil.which("chromium") or ("/usr/bin/chromium" if Path("/usr/bin/chromium").exists() else None)
    if found:
        return found
    if os.environ.get("CI"):
        pytest.fail("chromium is missing: .ci/run installs Debian's chromium package for this test")
    pytest.skip("chromium is not installed (Debian package 'chromium'); CI installs it")


def screenshot(page: Path, png: Path, profile: Path) -> subprocess.CompletedProcess[str]:
    command = [
        chromium(),
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--hide-scrollbars",
        f"--user-data-dir={profile}",
        f"--screenshot={png}",
        f"--window-size={WIDTH},{HEIGHT}",
        "--virtual-time-budget=4000",
        page.resolve().as_uri(),
    ]
    return subprocess.run(command, capture_output=True, text=True, timeout=180, check=False)


def test_animation_page_shows_the_robot(tmp_path: Path) -> None:
    binary = chromium()
    assert binary
    out = tmp_path / "results"
    assert main(["run", str(ROOT / "scenarios" / "reach.yaml"), "--out", str(out), "--quiet"]) == 0
    page = out / "reach.html"
    text = page.read_text(encoding="utf-8")
    assert "https://" not in text.split("<script>")[0] and "<link" not in text  # nothing to fetch

    png = tmp_path / "shot.png"
    result = screenshot(page, png, tmp_path / "profile")
    assert result.returncode == 0 and png.is_file(), result.stderr[-2000:]
    image = np.asarray(Image.open(png).convert("RGB"), dtype=int)
    assert image.shape[:2] == (HEIGHT, WIDTH)
    background = np.round(255 * np.array(BACKGROUND)).astype(int)
    # the page rendered its own background away from the robot (left edge, below the title bar)
    assert np.abs(image[100:110, 5:15] - background).max() <= 6, image[100, 5]
    centre = image[int(HEIGHT * 0.3) : int(HEIGHT * 0.7), int(WIDTH * 0.35) : int(WIDTH * 0.65)]
    robot = np.abs(centre - background).max(axis=2) > DIFFERENT
    assert robot.mean() > 0.10, f"only {robot.mean():.1%} of the image centre differs from the background"
