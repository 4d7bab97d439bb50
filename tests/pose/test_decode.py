"""Heatmap and SimCC decoding, and crop to image coordinates."""

from __future__ import annotations

import numpy as np
import pytest

from pose.decode import crop_to_image, decode_heatmaps, decode_simcc
from pose.errors import PoseError


def gaussian_maps(centres: np.ndarray, shape: tuple[int, int], sigma: float = 2.0) -> np.ndarray:
    """Heatmaps of shape (n, K, h, w), peak 1, centred at ``centres`` (n, K, 2) heatmap cells."""
    h, w = shape
    y, x = np.mgrid[0:h, 0:w]
    dx = x[None, None] - centres[..., 0, None, None]
    dy = y[None, None] - centres[..., 1, None, None]
    return np.exp(-(dx**2 + dy**2) / (2 * sigma**2)).astype(np.float32)


def test_sub_cell_peaks_within_a_third_of_a_cell() -> None:
    rng = np.random.default_rng(0)
    centres = rng.uniform(3, [45, 61], size=(4, 17, 2))  # inside a 64x48 map, off the border
    maps = gaussian_maps(centres, (64, 48))
    xy, score = decode_heatmaps(maps, input_size=(256, 192))
    assert xy.shape == (4, 17, 2) and score.shape == (4, 17)
    error_cells = np.abs(xy / 4.0 - centres)
    assert error_cells.max() <= 0.3
    # Better than the bare argmax: the quarter shift halves the mean error.
    assert error_cells.mean() < np.abs(np.round(centres) - centres).mean()
    assert np.all((score > 0.85) & (score <= 1.0))


def test_quarter_shift_towards_the_higher_neighbour() -> None:
    maps = np.zeros((1, 1, 5, 5))
    maps[0, 0, 2, 2] = 1.0
    maps[0, 0, 2, 3] = 0.6  # right higher than left
    maps[0, 0, 1, 2] = 0.5  # up higher than down
    xy, score = decode_heatmaps(maps, input_size=(5, 5))
    np.testing.assert_allclose(xy[0, 0], (2.25, 1.75))
    assert score[0, 0] == 1.0


def test_scale_is_input_over_heatmap_size() -> None:
    maps = np.zeros((1, 1, 8, 6))
    maps[0, 0, 5, 3] = 1.0  # a lone peak: neighbours equal, no shift
    xy, _ = decode_heatmaps(maps, input_size=(32, 24))
    np.testing.assert_allclose(xy[0, 0], (3 * 4.0, 5 * 4.0))


def test_peak_on_the_edge_is_not_moved_across_it() -> None:
    maps = gaussian_maps(np.array([[[0.0, 7.0], [5.0, 0.0]]]), (8, 6))
    xy, _ = decode_heatmaps(maps, input_size=(8, 6))
    np.testing.assert_allclose(xy[0], [[0.0, 7.0], [5.0, 0.0]])


def test_no_peak_gives_nan_and_nan_maps_score_zero() -> None:
    maps = np.zeros((1, 3, 4, 4))
    maps[0, 1] = np.nan
    maps[0, 2] = np.nan
    maps[0, 2, 1, 1] = 0.7  # a finite peak among NaNs still counts
    xy, score = decode_heatmaps(maps, input_size=(16, 16))
    assert np.isnan(xy[0, :2]).all()
    np.testing.assert_allclose(score[0], [0.0, 0.0, 0.7])
    np.testing.assert_allclose(xy[0, 2], (4.0, 4.0))


def test_empty_batch_of_heatmaps() -> None:
    xy, score = decode_heatmaps(np.zeros((0, 17, 64, 48), np.float32), input_size=(256, 192))
    assert xy.shape == (0, 17, 2) and score.shape == (0, 17)


def test_heatmap_shape_is_checked() -> None:
    with pytest.raises(PoseError, match=r"\(n, K, h, w\)"):
        decode_heatmaps(np.zeros((17, 64, 48)), input_size=(256, 192))


def test_simcc_known_argmax_and_min_score() -> None:
    sx = np.zeros((2, 3, 384))
    sy = np.zeros((2, 3, 512))
    sx[0, 0, 101] = 0.9
    sy[0, 0, 300] = 0.4
    sx[1, 2, 0] = 0.2
    sy[1, 2, 511] = 0.8
    xy, score = decode_simcc(sx, sy, split_ratio=2.0)
    np.testing.assert_allclose(xy[0, 0], (50.5, 150.0))
    np.testing.assert_allclose(xy[1, 2], (0.0, 255.5))
    assert score[0, 0] == pytest.approx(0.4) and score[1, 2] == pytest.approx(0.2)
    # Logits at or below 0 everywhere: found nowhere, as mmpose's -1.
    assert np.isnan(xy[0, 1]).all() and score[0, 1] == 0.0


def test_simcc_negative_logits_keep_their_score() -> None:
    sx = np.full((1, 1, 10), -3.0)
    sy = np.full((1, 1, 10), -1.0)
    sx[0, 0, 4] = -2.0
    xy, score = decode_simcc(sx, sy, split_ratio=1.0)
    assert score[0, 0] == -2.0 and np.isnan(xy).all()


def test_simcc_empty_batch_and_shapes() -> None:
    xy, score = decode_simcc(np.zeros((0, 26, 384)), np.zeros((0, 26, 512)), 2.0)
    assert xy.shape == (0, 26, 2) and score.shape == (0, 26)
    with pytest.raises(PoseError, match="SimCC"):
        decode_simcc(np.zeros((1, 17, 384)), np.zeros((1, 15, 512)), 2.0)


def test_crop_to_image_by_hand() -> None:
    # Crop 0: scale 2 and shift (100, 50); crop 1: a 90° turn plus shift (10, 20).
    affine = np.array(
        [
            [[2.0, 0.0, 100.0], [0.0, 2.0, 50.0]],
            [[0.0, -1.0, 10.0], [1.0, 0.0, 20.0]],
        ]
    )
    xy = np.array([[[0.0, 0.0], [3.0, 4.0]], [[3.0, 4.0], [np.nan, 1.0]]])
    uv = crop_to_image(xy, affine)
    np.testing.assert_allclose(uv[0], [[100.0, 50.0], [106.0, 58.0]])
    np.testing.assert_allclose(uv[1, 0], (10.0 - 4.0, 20.0 + 3.0))
    assert np.isnan(uv[1, 1]).all()


def test_crop_to_image_inverts_the_warp_that_cut_the_crop() -> None:
    cv2 = pytest.importorskip("cv2")
    to_crop = cv2.getAffineTransform(
        np.float32([[40, 30], [140, 30], [40, 230]]), np.float32([[0, 0], [96, 0], [0, 192]])
    )
    image_points = np.array([[[90.0, 130.0], [41.5, 229.0]]])
    crop_points = image_points @ to_crop[:, :2].T + to_crop[:, 2]
    back = crop_to_image(crop_points, cv2.invertAffineTransform(to_crop)[None])
    np.testing.assert_allclose(back, image_points, atol=1e-9)


def test_crop_to_image_empty_and_bad_shapes() -> None:
    assert crop_to_image(np.zeros((0, 15, 2)), np.zeros((0, 2, 3))).shape == (0, 15, 2)
    with pytest.raises(PoseError, match=r"\(n, 2, 3\)"):
        crop_to_image(np.zeros((2, 15, 2)), np.zeros((1, 2, 3)))
