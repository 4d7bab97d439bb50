"""A real browser opens the reports: headless Chromium's screenshot shows a laid-out page."""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from reports import figures
from reports.index import daily_path, experiments_path, index_path

from .conftest import NIGHTS

CHROMIUM = Path("/usr/bin/chromium")
WIDTH, HEIGHT = 1200, 2000

pytestmark = pytest.mark.skipif(
    not CHROMIUM.is_file(),
    reason="headless Chromium is not installed at /usr/bin/chromium (Debian's chromium "
           "package; `make test` installs it when run as root)")


def _screenshot(page: Path, tmp_path: Path) -> np.ndarray:
    shot = tmp_path / f"{page.stem}.png"
    profile = tmp_path / f"profile-{page.stem}"
    command = [str(CHROMIUM), "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
               "--no-first-run", "--disable-background-networking",
               "--disable-component-update", "--disable-sync", f"--user-data-dir={profile}",
               f"--screenshot={shot}", f"--window-size={WIDTH},{HEIGHT}", page.as_uri()]
    subprocess.run(command, capture_output=True, timeout=120, check=False)
    shutil.rmtree(profile, ignore_errors=True)
    assert shot.is_file(), f"Chromium wrote no screenshot of {page}"
    return np.asarray(Image.open(shot).convert("RGB"))


def _hex(colour: str) -> np.ndarray:
    return np.array([int(colour[k:k + 2], 16) for k in (1, 3, 5)])


def _near(pixels: np.ndarray, colour: str, tolerance: int = 12) -> int:
    return int((np.abs(pixels.astype(int) - _hex(colour)).max(axis=2) <= tolerance).sum())


@pytest.fixture(scope="module")
def pages(two_nights, written) -> dict[str, Path]:
    return {"daily": daily_path(two_nights, NIGHTS[1]),
            "experiments": experiments_path(two_nights), "index": index_path(two_nights)}


def test_the_daily_report_renders_with_its_figures(pages, tmp_path) -> None:
    pixels = _screenshot(pages["daily"], tmp_path)
    assert pixels.shape[:2] == (HEIGHT, WIDTH)
    colours = np.unique(pixels.reshape(-1, 3), axis=0)
    # A blank page has a handful of colours, antialiased text about 1,500; whether the figures
    # are drawn is the palette's check below.
    assert len(colours) > 500, "the page looks blank: too few colours"
    # The figures are drawn: the bars of the first two activities (the palette's blue, also
    # the page's accent colour, and its orange, which only figures use).
    assert _near(pixels, figures.PALETTE[0]) > 10000
    assert _near(pixels, figures.PALETTE[1]) > 1000
    # Laid out in full width, not a narrow strip: ink on both halves of the page.
    ink = pixels.min(axis=2) < 128
    assert ink[:, : WIDTH // 2].sum() > 1000 and ink[:, WIDTH // 2:].sum() > 1000


def test_the_figure_check_sees_missing_figures(pages, tmp_path) -> None:
    """The control: the same page with its images broken fails the checks above."""
    text = pages["daily"].read_text()
    broken = tmp_path / "broken.html"
    broken.write_text(re.sub(r'src="data:image/png;base64,[^"]+"',
                             'src="data:image/png;base64,AAAA"', text))
    pixels = _screenshot(broken, tmp_path)
    assert _near(pixels, figures.PALETTE[1]) < 1000
    assert _near(pixels, figures.PALETTE[0]) < 10000


def test_the_experiments_report_and_the_index_render(pages, tmp_path) -> None:
    for name in ("experiments", "index"):
        pixels = _screenshot(pages[name], tmp_path)
        ink = pixels.min(axis=2) < 128
        assert ink.sum() > 2000, f"the {name} page looks blank"
