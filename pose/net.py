"""A small heatmap network for 2D person pose, fast enough for a robot's CPU.

An encoder halves the crop five times (stride 32: at the bottom one cell sees the whole person,
so head, hands and feet are judged together, which telling left from right needs), and a
decoder climbs back to stride 4 with the encoder's maps added at each level (a feature-pyramid
decoder, as SimpleBaseline and HRNet's heads do with fewer parameters). The output is one
heatmap per joint of the ``awh15`` set (:data:`ingest.msgs.definitions.JOINT_NAMES`), its peak
at the joint: crop pixel = heatmap pixel * :data:`STRIDE` (mmpose's convention).
"""

from __future__ import annotations

import torch
from torch import nn

from ingest.msgs.definitions import JOINT_NAMES

#: Crop pixels per heatmap pixel, both axes.
STRIDE = 4
#: Crop size (height, width), pixels: a standing person's 4:3 box.
INPUT_SIZE = (128, 96)
#: Channels per encoder level (strides 2, 4, 8, 16, 32), as multiples of ``width``.
_LEVELS = (1, 2, 3, 4, 6)


def _conv(c_in: int, c_out: int, stride: int = 1) -> nn.Sequential:
    return nn.Sequential(nn.Conv2d(c_in, c_out, 3, stride, 1, bias=False), nn.BatchNorm2d(c_out),
                         nn.ReLU(inplace=True))


def _separable(c: int) -> nn.Sequential:
    # Depthwise then pointwise: at stride 4 a full 3x3 conv would cost most of the network.
    return nn.Sequential(nn.Conv2d(c, c, 3, 1, 1, groups=c, bias=False), nn.BatchNorm2d(c),
                         nn.ReLU(inplace=True), nn.Conv2d(c, c, 1, bias=False),
                         nn.BatchNorm2d(c), nn.ReLU(inplace=True))


class HeatmapNet(nn.Module):
    """Crops in, one heatmap per joint out.

    Parameters
    ----------
    width : int
        Channels of the first level; the others are multiples of it (12: about 180k
        parameters; 4: a toy for tests).
    joints : int
        Heatmaps out.

    Notes
    -----
    ``forward`` takes float32 of shape (n, 3, H, W), normalised with
    :func:`pose.crops.normalise`, H and W multiples of 32, and returns float32 of shape
    (n, joints, H / 4, W / 4).
    """

    def __init__(self, width: int = 12, joints: int = len(JOINT_NAMES)) -> None:
        super().__init__()
        ch = [width * m for m in _LEVELS]
        self.width, self.joints = width, joints
        self.stem = _conv(3, ch[0], 2)
        self.down = nn.ModuleList([
            _conv(ch[0], ch[1], 2),
            nn.Sequential(_conv(ch[1], ch[2], 2), _conv(ch[2], ch[2])),
            nn.Sequential(_conv(ch[2], ch[3], 2), _conv(ch[3], ch[3])),
            nn.Sequential(_conv(ch[3], ch[4], 2), _conv(ch[4], ch[4])),
        ])
        # Decoder levels at strides 16, 8 and 4: the coarser map brought to the level's channels
        # and upsampled, plus the encoder's map of that level.
        self.up = nn.ModuleList([nn.Conv2d(ch[i + 1], ch[i], 1, bias=False) for i in (3, 2, 1)])
        self.refine = nn.ModuleList([_conv(ch[3], ch[3]), _conv(ch[2], ch[2]),
                                     _separable(ch[1])])
        self.head = nn.Conv2d(ch[1], joints, 1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Heatmaps of shape (n, joints, H / 4, W / 4) for crops of shape (n, 3, H, W)."""
        skips = []
        y = self.stem(x)
        for block in self.down:
            y = block(y)
            skips.append(y)
        y = skips.pop()
        for up, refine in zip(self.up, self.refine, strict=True):
            y = nn.functional.interpolate(up(y), scale_factor=2.0, mode="nearest")
            y = refine(y + skips.pop())
        return self.head(y)


def parameter_count(model: nn.Module) -> int:
    """Trainable parameters of ``model``."""
    return sum(p.numel() for p in model.parameters() if p.requires_grad)
