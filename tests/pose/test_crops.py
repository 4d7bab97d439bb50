"""Person crops: boxes, the crop affine against a hand computation, and OpenCV's warp."""

from __future__ import annotations

import numpy as np

from pose.crops import crop_people, crop_to_image_affines, invert_affines, normalise, person_boxes


def test_a_box_frames_the_valid_joints_padded_to_the_aspect_ratio() -> None:
    uv = np.array([[[100.0, 50.0], [140.0, 250.0], [900.0, 900.0]]])
    valid = np.array([[True, True, False]])
    (box,) = person_boxes(uv, valid, aspect=0.75, padding=1.25)
    # Joints span 40 x 200 px around (120, 150); padded 50 x 250; widened to 0.75 = 187.5 x 250.
    np.testing.assert_allclose(box, [120.0, 150.0, 187.5, 250.0])


def test_a_skeleton_without_valid_joints_has_no_box() -> None:
    boxes = person_boxes(np.zeros((1, 15, 2)), np.zeros((1, 15), bool), aspect=0.75)
    assert np.isnan(boxes).all()


def test_the_affine_takes_the_crops_corners_to_the_boxs_corners() -> None:
    box = np.array([[100.0, 200.0, 48.0, 64.0]])
    (m,) = crop_to_image_affines(box, (128, 96))
    corner = m @ np.array([-0.5, -0.5, 1.0])  # the crop's top-left edge
    np.testing.assert_allclose(corner, [76.0, 168.0])
    far = m @ np.array([95.5, 127.5, 1.0])
    np.testing.assert_allclose(far, [124.0, 232.0])
    (back,) = invert_affines(m[None])
    np.testing.assert_allclose(back @ np.r_[far, 1.0], [95.5, 127.5])


def test_a_crop_shows_what_the_image_shows_at_the_affines_pixels() -> None:
    rng = np.random.default_rng(0)
    image = rng.integers(0, 255, (480, 640, 3), dtype=np.uint8)
    # A box of exactly the crop's size, on whole pixels: the crop is a plain slice.
    box = np.array([[300.0 - 0.5 + 24, 100.0 - 0.5 + 32, 48.0, 64.0]])
    crops, to_image = crop_people([image], np.array([0]), box, (64, 48))
    np.testing.assert_array_equal(crops[0], image[100:164, 300:348])
    np.testing.assert_allclose(to_image[0] @ np.array([0.0, 0.0, 1.0]), [300.0, 100.0])


def test_outside_the_image_is_black() -> None:
    image = np.full((10, 10, 3), 200, np.uint8)
    crops, _ = crop_people([image], np.array([0]), np.array([[0.0, 0.0, 8.0, 8.0]]), (8, 8))
    assert (crops[0, :3, :3] == 0).all() and (crops[0, 5:, 5:] == 200).all()


def test_normalise_is_channels_first_with_the_mmpose_mean_and_std() -> None:
    crops = np.zeros((2, 4, 3, 3), np.uint8)
    crops[..., 0] = 255
    out = normalise(crops)
    assert out.shape == (2, 3, 4, 3) and out.dtype == np.float32
    np.testing.assert_allclose(out[0, 0, 0, 0], (255 - 123.675) / 58.395, rtol=1e-6)
    np.testing.assert_allclose(out[0, 2, 0, 0], -103.53 / 57.375, rtol=1e-6)
