"""Figures: identical bytes for identical data, and no software version in the PNG."""

from __future__ import annotations

import matplotlib
import numpy as np

from reports import figures, html


def _chunks(png: bytes) -> list[bytes]:
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    out, at = [], 8
    while at < len(png):
        length = int.from_bytes(png[at:at + 4], "big")
        out.append(png[at + 4:at + 8])
        at += 12 + length
    return out


def test_the_same_data_gives_the_same_bytes() -> None:
    values = np.arange(12.0).reshape(3, 4) / 11
    one = figures.matrix(values, list("abc"), list("wxyz"), "t", "x", "y", marks=[(0, 1)])
    two = figures.matrix(values.copy(), list("abc"), list("wxyz"), "t", "x", "y",
                         marks=[(0, 1)])
    assert one == two
    assert figures.scree([1, 2, 3], [3.0, 1.0, 0.5], 2, "s", "k", "v") == figures.scree(
        [1, 2, 3], [3.0, 1.0, 0.5], 2, "s", "k", "v")


def test_png_metadata_is_fixed() -> None:
    png = figures.timeline(list(range(24)), [("a", np.ones(24))])
    assert _chunks(png) == [b"IHDR", b"pHYs", b"IDAT", b"IEND"]  # no text: no version, no date


def test_the_machine_style_does_not_leak_in() -> None:
    series = [("a", np.arange(24.0))]
    plain = figures.timeline(list(range(24)), series)
    with matplotlib.rc_context({"font.size": 30, "axes.facecolor": "black",
                                "lines.linewidth": 9}):
        assert figures.timeline(list(range(24)), series) == plain


def test_html_escapes_and_inlines() -> None:
    assert html.esc('<a href="x">') == "&lt;a href=&quot;x&quot;&gt;"
    tag = html.figure(b"\x89PNG", "alt <text>")
    assert tag.startswith('<figure><img src="data:image/png;base64,')
    assert "alt &lt;text&gt;" in tag
