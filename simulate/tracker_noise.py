"""The skeleton tracker's position noise: depth-dependent, correlated in time, rare outliers.

An OpenNI-like tracker fits its skeleton to a depth blob frame by frame and smooths the result,
so its error drifts rather than flickers: AR(1) noise along the frames. Fitting is noisier than
a depth pixel: a floor of 1 cm plus 1.5 times the depth noise of a Kinect-like sensor along the
line of sight (:meth:`simulate.geometry.CameraModel.depth_sigma`), 0.8 cm plus 0.3 cm per metre
across it. Joints the tracker only guesses (confidence below 1) are four times as noisy, and now
and then a joint jumps by about 30 cm for a frame.

The daily robot logs and the CAD-120 set both use it; they log at different rates, so the
smoothing is given as the correlation between consecutive frames (:func:`frame_correlation`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.signal import lfilter

from simulate.geometry import CameraModel

OUTLIER_RATE = 0.004  # per joint and frame
OUTLIER_SIGMA_M = 0.3
#: The correlation of the noise between frames 8/30 s apart (the daily logger's period).
REFERENCE_CORRELATION = 0.6
REFERENCE_PERIOD_S = 8 / 30


@dataclass(frozen=True, eq=False)
class Jitter:
    """Noise to add to a track's reported joints.

    Attributes
    ----------
    noise : ndarray of shape (n, j, 3), float64
        Metres, in the order (lateral, lateral, depth) of the axes it was drawn for.
    outlier : ndarray of shape (n, j), bool
        The joints that also jump.
    jumps : ndarray of shape (outlier.sum(), 3), float64
        Their jumps, metres, in ``outlier``'s row-major order.
    """

    noise: np.ndarray
    outlier: np.ndarray
    jumps: np.ndarray

    def apply(self, reported: np.ndarray, depth_axis: int = 2) -> np.ndarray:
        """``reported`` (n, j, 3) with the noise and the jumps added (a new array); the noise's
        depth component goes to ``depth_axis``, the lateral ones to the other axes in order."""
        order = [a for a in range(3) if a != depth_axis]
        noise = np.empty_like(self.noise)
        noise[..., order] = self.noise[..., :2]
        noise[..., depth_axis] = self.noise[..., 2]
        out = reported + noise
        out[self.outlier] += self.jumps
        return out


def frame_correlation(period_s: float) -> float:
    """The AR(1) coefficient between frames ``period_s`` apart, for one smoothing time."""
    return float(REFERENCE_CORRELATION ** (period_s / REFERENCE_PERIOD_S))


def ar1_noise(rng: np.random.Generator, shape: tuple[int, ...], rho: float) -> np.ndarray:
    """Unit-variance AR(1) noise along axis 0 (stationary from the first frame)."""
    e = rng.standard_normal(shape)
    e[0] /= np.sqrt(1 - rho * rho)  # start in the stationary distribution
    return lfilter([np.sqrt(1 - rho * rho)], [1.0, -rho], e, axis=0)


def draw_jitter(depth: np.ndarray, confidence: np.ndarray, rho: float,
                rng: np.random.Generator, joint_scale: np.ndarray | None = None) -> Jitter:
    """The noise of one track.

    Parameters
    ----------
    depth : ndarray of shape (n, j)
        Each joint's distance along the camera's line of sight, metres.
    confidence : ndarray of shape (n, j)
        The tracker's confidence (1 seen, below 1 guessed).
    rho : float
        Correlation between consecutive frames (:func:`frame_correlation`).
    rng : numpy Generator
    joint_scale : ndarray of shape (j,), optional
        A factor on each joint's noise (default 1).
    """
    z = np.maximum(depth, 0.3)
    sig_depth = 0.01 + 1.5 * CameraModel.depth_sigma(z)
    sig_lat = 0.008 + 0.003 * z
    noise = ar1_noise(rng, (*depth.shape, 3), rho)
    noise *= np.stack([sig_lat, sig_lat, sig_depth], -1)
    noise *= np.where(confidence < 1.0, 4.0, 1.0)[..., None]  # guesses are poor
    if joint_scale is not None:
        noise *= np.asarray(joint_scale)[:, None]
    outlier = rng.random(depth.shape) < OUTLIER_RATE
    jumps = rng.normal(0.0, OUTLIER_SIGMA_M, (int(outlier.sum()), 3))
    return Jitter(noise, outlier, jumps)
