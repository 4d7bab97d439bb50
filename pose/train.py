"""``awh pose train``: a :class:`pose.net.HeatmapNet` learned from images with known 2D joints.

Targets are Gaussians of peak 1 centred at the true joint's crop pixel divided by the stride
(:data:`pose.net.STRIDE`, mmpose's convention), and the loss is their mean squared difference
from the predicted heatmaps, weighted per joint (1 where the joint is seen, less where it is
hidden: its place is still on the body; 0 outside the crop) and per pixel (more at the peak,
:data:`FOREGROUND`). Each sample's box is jittered in scale and position, its light in
brightness and contrast, and half the crops are mirrored with their left and right joints
exchanged, so that a side is read from the person, not from where it lies in the crop.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import torch

from ingest.msgs.definitions import JOINT_NAMES
from pose.crops import normalise
from pose.decode import crop_to_image, decode_heatmaps
from pose.errors import PoseError
from pose.evaluation import ErrorComparison, compare_errors, facing_camera
from pose.export import export_model
from pose.net import INPUT_SIZE, STRIDE, HeatmapNet, parameter_count
from pose.training_data import PoseSamples, Progress, load_samples

#: Target Gaussian's standard deviation, heatmap pixels.
SIGMA = 2.0
#: Jitter of the box: scale factor range, and shift as a share of the box's size.
SCALE_RANGE = (0.85, 1.15)
SHIFT = 0.08
#: Light jitter: contrast factor range and brightness offset (0..255 pixels).
CONTRAST_RANGE = (0.7, 1.3)
BRIGHTNESS = 25.0
#: Extra loss weight of a target's peak over its background. A Gaussian covers a few of the
#: heatmap's hundreds of pixels: unweighted, predicting zeros everywhere is a deep minimum that
#: plain MSE leaves slowly (in a short CPU budget, not at all).
FOREGROUND = 10.0
#: Loss weight of a joint inside the crop that is hidden.
HIDDEN_WEIGHT = 0.25
#: Share of the messages held out for validation (whole tracks).
VALIDATION_SHARE = 0.1
LEARNING_RATE = 2e-3
WARMUP_STEPS = 50

#: Where each joint goes when a crop is mirrored: left and right exchanged.
FLIP_ORDER = np.array([JOINT_NAMES.index(n.replace("left_", "right_") if n.startswith("left_")
                                         else n.replace("right_", "left_"))
                       for n in JOINT_NAMES])


@dataclass(frozen=True)
class TrainingReport:
    """What ``awh pose train`` did.

    Attributes
    ----------
    samples, validation_samples : int
        Person crops trained on, and held out (whole tracks).
    epochs : int
    seconds : float
        Wall time of the training loop, seconds.
    final_loss : float
        Mean loss of the last epoch.
    parameters : int
    errors : dict of str to ErrorComparison
        Held-out 2D errors of the tracker and the model (:func:`pose.evaluation.compare_errors`).
    model_path, torchscript_path : Path
    device : str
    """

    samples: int
    validation_samples: int
    epochs: int
    seconds: float
    final_loss: float
    parameters: int
    errors: dict[str, ErrorComparison]
    model_path: Path
    torchscript_path: Path
    device: str

    @property
    def validation_px(self) -> float:
        """The model's mean held-out error over all counted joints, pixels."""
        return self.errors["all"].model_px


def render_targets(uv: np.ndarray, size: tuple[int, int], sigma: float = SIGMA) -> np.ndarray:
    """Gaussian heatmaps, float32 of shape (n, k, h, w), peak 1 at ``uv`` (heatmap pixels).

    Parameters
    ----------
    uv : ndarray of shape (n, k, 2)
        Joint positions in heatmap pixels (crop pixels / stride); NaN gives an empty map.
    size : (int, int)
        (h, w) of the heatmaps.
    """
    h, w = size
    xs = np.arange(w, dtype=np.float32)
    ys = np.arange(h, dtype=np.float32)
    gx = np.exp(-(xs - uv[..., :1].astype(np.float32)) ** 2 / (2 * sigma**2))
    gy = np.exp(-(ys - uv[..., 1:].astype(np.float32)) ** 2 / (2 * sigma**2))
    maps = gy[..., :, None] * gx[..., None, :]
    return np.nan_to_num(maps, nan=0.0)


def _to_crop(uv: np.ndarray, to_image: np.ndarray) -> np.ndarray:
    a = np.linalg.inv(to_image[:, :, :2])
    return np.einsum("nij,nkj->nki", a, uv - to_image[:, None, :, 2])


def make_batch(samples: PoseSamples, index: np.ndarray, rng: np.random.Generator | None
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Model inputs, targets and joint weights of ``samples[index]``.

    Parameters
    ----------
    samples : PoseSamples
    index : ndarray of int, shape (b,)
    rng : numpy Generator, optional
        Draws the augmentation; None: the inference crop as it is.

    Returns
    -------
    inputs : ndarray of float32, shape (b, 3, H, W)
    targets : ndarray of float32, shape (b, 15, H / 4, W / 4)
    weights : ndarray of float32, shape (b, 15)
    """
    (height, width), (mh, mw) = samples.input_size, samples.margin
    b = len(index)
    uv = _to_crop(samples.true_uv[index], samples.to_image[index])
    centre = np.array([(width - 1) / 2.0, (height - 1) / 2.0])
    if rng is None:
        scale, shift, flip = np.ones(b), np.zeros((b, 2)), np.zeros(b, bool)
    else:
        scale = rng.uniform(*SCALE_RANGE, b)
        shift = rng.uniform(-SHIFT, SHIFT, (b, 2)) * np.array([width, height])
        flip = rng.random(b) < 0.5
    crops = np.empty((b, height, width, 3), np.uint8)
    for i, k in enumerate(index.tolist()):
        sx = -scale[i] if flip[i] else scale[i]
        # Training crop pixel q -> stored crop pixel: centre + scale * (q - centre) + shift,
        # mirrored in x, then moved by the margin.
        m = np.array([[sx, 0.0, centre[0] * (1 - sx) + shift[i, 0] + mw],
                      [0.0, scale[i], centre[1] * (1 - scale[i]) + shift[i, 1] + mh]])
        cv2.warpAffine(samples.crops[k], m, (width, height), dst=crops[i],
                       flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
                       borderMode=cv2.BORDER_CONSTANT, borderValue=(0, 0, 0))
    q = (uv - centre - shift[:, None, :]) / scale[:, None, None] + centre
    q[flip, :, 0] = width - 1 - q[flip, :, 0]
    visible, inside = samples.visible[index].copy(), samples.inside[index].copy()
    q[flip], visible[flip], inside[flip] = (q[flip][:, FLIP_ORDER], visible[flip][:, FLIP_ORDER],
                                            inside[flip][:, FLIP_ORDER])
    with np.errstate(invalid="ignore"):
        in_crop = inside & (q[..., 0] > -0.5) & (q[..., 0] < width - 0.5) \
            & (q[..., 1] > -0.5) & (q[..., 1] < height - 0.5)
    weights = np.where(in_crop, np.where(visible, 1.0, HIDDEN_WEIGHT), 0.0).astype(np.float32)
    targets = render_targets(np.where(in_crop[..., None], q / STRIDE, np.nan),
                             (height // STRIDE, width // STRIDE))
    pixels = crops.astype(np.float32)
    if rng is not None:
        contrast = rng.uniform(*CONTRAST_RANGE, (b, 1, 1, 1)).astype(np.float32)
        brightness = rng.uniform(-BRIGHTNESS, BRIGHTNESS, (b, 1, 1, 1)).astype(np.float32)
        mean = pixels.mean(axis=(1, 2, 3), keepdims=True)
        pixels = np.clip((pixels - mean) * contrast + mean + brightness, 0, 255)
    return normalise(pixels), targets, weights


def heatmap_loss(predicted: torch.Tensor, targets: torch.Tensor, weights: torch.Tensor,
                 foreground: float = FOREGROUND) -> torch.Tensor:
    """Mean squared heatmap error, each joint's map weighted by its weight, and each pixel by
    ``1 + foreground * target``.

    Parameters
    ----------
    predicted, targets : Tensor of shape (n, k, h, w)
    weights : Tensor of shape (n, k)
    foreground : float
        Extra weight at the peak.
    """
    pixel = 1.0 + foreground * targets
    return (weights[:, :, None, None] * pixel * (predicted - targets) ** 2).mean()


def split_by_track(track: np.ndarray, share: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Indices (train, held out): whole tracks held out until ``share`` of the samples are.

    With a single track the samples themselves are split (every tenth held out).
    """
    tracks = np.unique(track)
    if len(tracks) < 2:
        held = np.arange(len(track)) % max(round(1 / share), 2) == 0
        return np.flatnonzero(~held), np.flatnonzero(held)
    order = np.random.default_rng(seed).permutation(tracks)
    counts = np.array([(track == t).sum() for t in order])
    chosen = order[: int(np.searchsorted(np.cumsum(counts), share * len(track))) + 1]
    held = np.isin(track, chosen)
    return np.flatnonzero(~held), np.flatnonzero(held)


def resolve_device(device: str) -> torch.device:
    """``auto`` (CUDA when present), ``cpu`` or ``cuda``."""
    if device == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if device not in ("cpu", "cuda"):
        raise PoseError(f"device {device!r} should be auto, cpu or cuda")
    if device == "cuda" and not torch.cuda.is_available():
        raise PoseError("device 'cuda' was asked for, but this torch sees no CUDA GPU; "
                        "use --device cpu or auto")
    return torch.device(device)


def epoch_order(rng: np.random.Generator, facing: np.ndarray, balance: bool) -> np.ndarray:
    """The samples of one epoch, as many as there are: a permutation, or (``balance``) drawn
    with replacement so that people facing the camera and facing away come equally often.

    Parameters
    ----------
    rng : numpy Generator
    facing : ndarray of float, shape (n,)
        :func:`pose.evaluation.facing_camera` (NaN: either way).
    balance : bool
    """
    n = len(facing)
    toward, away = facing == 1, facing == 0
    if not balance or not toward.any() or not away.any():
        return rng.permutation(n)
    # Where most people turn their backs to the robot, the side of a joint is best guessed from
    # where it lies: balanced, the network has to read the head's face or hair instead.
    weight = np.where(toward, 0.5 / toward.sum(), np.where(away, 0.5 / away.sum(), 0.0))
    unknown = ~(toward | away)
    if unknown.any():
        weight = 0.9 * weight + np.where(unknown, 0.1 / unknown.sum(), 0.0)
    return rng.choice(n, n, replace=True, p=weight / weight.sum())


def fit_heatmap_net(samples: PoseSamples, *, epochs: int, seed: int, batch_size: int = 32,
                    width: int = 12, balance: bool = True, device: str = "auto",
                    progress: Progress | None = None) -> tuple[HeatmapNet, float]:
    """Train a fresh :class:`HeatmapNet` on ``samples``; the same seed gives the same weights.

    ``balance``: draw people facing the camera as often as people facing away
    (:func:`epoch_order`).

    Returns
    -------
    model : HeatmapNet
        In eval mode, on the CPU.
    final_loss : float
        Mean loss of the last epoch.
    """
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    target = resolve_device(device)
    model = HeatmapNet(width).to(target)
    optimiser = torch.optim.Adam(model.parameters(), lr=LEARNING_RATE)
    steps_per_epoch = math.ceil(len(samples) / batch_size)
    total = max(epochs * steps_per_epoch, 1)

    def rate(step: int) -> float:  # linear warm-up, then cosine down to zero
        if step < WARMUP_STEPS:
            return (step + 1) / WARMUP_STEPS
        return 0.5 * (1 + math.cos(math.pi * (step - WARMUP_STEPS)
                                   / max(total - WARMUP_STEPS, 1)))

    schedule = torch.optim.lr_scheduler.LambdaLR(optimiser, rate)
    facing = facing_camera(samples.true_uv)
    deterministic = (torch.are_deterministic_algorithms_enabled(),
                     torch.is_deterministic_algorithms_warn_only_enabled())
    torch.use_deterministic_algorithms(True, warn_only=True)
    loss_mean = float("nan")
    try:
        model.train()
        for epoch in range(epochs):
            started, losses = time.monotonic(), []
            order = epoch_order(rng, facing, balance)
            for first in range(0, len(order), batch_size):
                inputs, targets, weights = make_batch(samples, order[first:first + batch_size],
                                                      rng)
                x = torch.from_numpy(inputs).to(target)
                y = torch.from_numpy(targets).to(target)
                w = torch.from_numpy(weights).to(target)
                loss = heatmap_loss(model(x), y, w)
                optimiser.zero_grad(set_to_none=True)
                loss.backward()
                optimiser.step()
                schedule.step()
                losses.append(float(loss.detach()))
            loss_mean = float(np.mean(losses))
            if progress is not None:
                progress(f"epoch {epoch + 1}/{epochs}: loss {loss_mean * 1e3:.3f}e-3, "
                         f"{time.monotonic() - started:.0f} s")
    finally:
        torch.use_deterministic_algorithms(deterministic[0], warn_only=deterministic[1])
    return model.cpu().eval(), loss_mean


def predict_image_uv(model: torch.nn.Module, samples: PoseSamples, batch_size: int = 64
                     ) -> np.ndarray:
    """The model's joints for each sample's inference crop, image pixels (n, 15, 2).

    Decoded as the inference core decodes (:func:`pose.decode.decode_heatmaps`); a joint the
    model finds nowhere keeps the tracker's pixel, as refinement keeps it.
    """
    out = []
    model.eval()
    with torch.no_grad():
        for first in range(0, len(samples), batch_size):
            index = np.arange(first, min(first + batch_size, len(samples)))
            inputs, _, _ = make_batch(samples, index, None)
            out.append(decode_heatmaps(model(torch.from_numpy(inputs)).numpy(),
                                       samples.input_size)[0])
    crop_uv = np.concatenate(out) if out else np.zeros((0, len(JOINT_NAMES), 2))
    uv = crop_to_image(crop_uv, samples.to_image)
    return np.where(np.isnan(uv), samples.reported_uv, uv)


def evaluate(model: torch.nn.Module, samples: PoseSamples) -> dict[str, ErrorComparison]:
    """Tracker against model on ``samples`` (:func:`pose.evaluation.compare_errors`)."""
    return compare_errors(samples.reported_uv, predict_image_uv(model, samples),
                          samples.true_uv, samples.inside, samples.visible, samples.snapped,
                          samples.swapped)


def train_pose_model(dirs: list[Path], out: Path, *, epochs: int = 8, seed: int = 0,
                     input_size: tuple[int, int] = INPUT_SIZE, batch_size: int = 32,
                     max_samples: int | None = None, width: int = 12, balance: bool = True,
                     device: str = "auto", progress: Progress | None = None) -> TrainingReport:
    """Read the simulator folders, train, hold out whole tracks, export ONNX and TorchScript.

    Parameters
    ----------
    dirs : list of Path
        Simulator output folders (:mod:`pose.training_data`).
    out : Path
        The ONNX file to write; the TorchScript goes beside it with suffix ``.pt``.
    epochs, seed, batch_size : int
    input_size : (int, int)
        Crop (H, W), pixels; multiples of 32.
    max_samples : int, optional
        Messages drawn at random before reading (None: all).
    width : int
        :class:`HeatmapNet` width.
    balance : bool
        People facing the camera drawn as often as people facing away (:func:`epoch_order`).
    device : str
        ``auto``, ``cpu`` or ``cuda``.
    progress : callable of str, optional

    Returns
    -------
    TrainingReport
    """
    used = resolve_device(device)  # before minutes of reading, not after
    samples = load_samples(dirs, input_size, max_samples, seed, progress)
    train_index, held_index = split_by_track(samples.track, VALIDATION_SHARE, seed)
    train, held = samples.subset(train_index), samples.subset(held_index)
    if progress is not None:
        progress(f"training on {len(train)} crops, {len(held)} held out")
    started = time.monotonic()
    model, final_loss = fit_heatmap_net(train, epochs=epochs, seed=seed, batch_size=batch_size,
                                        width=width, balance=balance, device=device,
                                        progress=progress)
    seconds = time.monotonic() - started
    errors = evaluate(model, held)
    onnx_path, script_path = export_model(model, out, input_size)
    return TrainingReport(len(train), len(held), epochs, seconds, final_loss,
                          parameter_count(model), errors, onnx_path, script_path,
                          str(used))


def evaluate_model_file(path: Path, dirs: list[Path], *, max_samples: int | None = None,
                        seed: int = 0, device: str = "auto", progress: Progress | None = None
                        ) -> tuple[int, dict[str, ErrorComparison]]:
    """A model file's 2D errors against the tracker's on simulator folders not trained on.

    The file is opened, run and decoded by the inference core (:func:`pose.model_file.load_model`),
    on the crops inference cuts, so the figures are those ``awh refine`` would reach.

    Parameters
    ----------
    path : Path
        ONNX or TorchScript pose model (any joint set the core maps to ours).
    dirs : list of Path
        Simulator output folders (:mod:`pose.training_data`).
    max_samples : int, optional
        Messages drawn at random (None: all).
    seed : int
    device : str
    progress : callable of str, optional

    Returns
    -------
    (int, dict of str to ErrorComparison)
        The crops measured, and :func:`pose.evaluation.compare_errors`.
    """
    from pose.joint_sets import map_to_awh
    from pose.model_file import load_model

    model = load_model(path, device=device)
    samples = load_samples(dirs, model.input_size, max_samples, seed, progress)
    (height, width), (mh, mw) = samples.input_size, samples.margin
    parts = []
    for first in range(0, len(samples), model.batch_size):
        crops = samples.crops[first:first + model.batch_size, mh:mh + height, mw:mw + width]
        xy, score = model.predict(model.normalize(crops))
        parts.append(map_to_awh(xy, score, model.joint_set)[0])
    uv = crop_to_image(np.concatenate(parts), samples.to_image)
    predicted = np.where(np.isnan(uv), samples.reported_uv, uv)
    return len(samples), compare_errors(samples.reported_uv, predicted, samples.true_uv,
                                        samples.inside, samples.visible, samples.snapped,
                                        samples.swapped)
