"""What a cheap camera does to the light reaching it: exposure, white balance, blur, noise, tone curve.

Auto-exposure and white balance drift from frame to frame (a first-order autoregressive walk), the
robot's shaking smears some frames along a random, mostly horizontal line, and sensor noise has a
shot (signal-dependent) and a read part. Everything is drawn from the generator the camera passes in,
so the same seed gives the same frames. A frame's draws (`Shutter`) are taken when the frame is taken
and applied when it is rendered, so a simulator may render only the frames something looks at and
still give every frame exactly the pixels it would have had.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np
import numpy.typing as npt

Image = npt.NDArray[np.uint8]
Frame = npt.NDArray[np.float32]

_DRIFT = 0.7  # frame-to-frame correlation of exposure and white balance
_EXPOSURE_SIGMA = 0.25  # log-gain spread of auto-exposure
_TEMPERATURE_SIGMA = 0.08  # red-versus-blue gain spread of white balance
_TINT_SIGMA = 0.03  # green gain spread
_BLUR_SHARE = 0.5  # share of frames smeared by motion
_BLUR_MAX_PX = 6.0  # longest smear, pixels


@dataclass(frozen=True, slots=True)
class Shutter:
    """One frame's share of the lens's randomness, drawn when the frame is taken.

    Args:
        gains: Exposure times white balance, per RGB channel.
        smear: Motion-blur kernel (None: a sharp frame).
        noise_row: Top row of the frame's patch of the noise bank.
        noise_col: Left column of that patch.
    """

    gains: Frame
    smear: Frame | None
    noise_row: int
    noise_col: int


class Lens:
    """A phone camera's response, with its own per-camera settings and per-frame drift.

    Args:
        rng: The camera's generator (settings drawn now, drift and noise per frame).
        height: Frame height, pixels.
        width: Frame width, pixels.
    """

    def __init__(self, rng: np.random.Generator, height: int, width: int) -> None:
        self.rng = rng
        self.height, self.width = height, width
        gamma = rng.uniform(0.8, 1.25)
        self._curve = np.clip(255.0 * (np.arange(256) / 255.0) ** gamma, 0, 255).astype(np.uint8)
        self._read_noise = np.float32(rng.uniform(1.5, 5.0))
        self._shot_noise = np.float32(rng.uniform(0.2, 0.5))
        v, u = np.mgrid[0:height, 0:width].astype(np.float32)
        r2 = ((u - width / 2) ** 2 + (v - height / 2) ** 2) / ((width / 2) ** 2 + (height / 2) ** 2)
        self._vignette = (1.0 - rng.uniform(0.0, 0.3) * r2)[:, :, None].astype(np.float32)
        self._noise_bank = rng.normal(0.0, 1.0, size=(2 * height, 2 * width, 3)).astype(np.float32)
        self._state = rng.normal(0.0, 1.0, size=3)  # exposure, temperature, tint, in standard units

    def draw(self) -> Shutter:
        """Take the next frame's draws: advance the exposure and white-balance walk, blur, noise patch."""
        rng = self.rng
        self._state = _DRIFT * self._state + math.sqrt(1.0 - _DRIFT**2) * rng.normal(0.0, 1.0, size=3)
        exposure, temperature, tint = self._state * (_EXPOSURE_SIGMA, _TEMPERATURE_SIGMA, _TINT_SIGMA)
        gains = math.exp(exposure) * np.array(
            [1.0 + temperature, 1.0 + tint, 1.0 - temperature], dtype=np.float32
        )
        smear = self._smear(rng) if rng.random() < _BLUR_SHARE else None
        row, col = int(rng.integers(0, self.height)), int(rng.integers(0, self.width))
        return Shutter(gains, smear, row, col)

    def develop(self, radiance: Frame, shutter: Shutter) -> Image:
        """A frame's radiance (H x W x 3 float, 0-255 levels) as recorded with its `shutter`: uint8 RGB."""
        frame = radiance * (self._vignette * shutter.gains)
        if shutter.smear is not None:
            frame = np.asarray(cv2.filter2D(frame, -1, shutter.smear), dtype=np.float32)
        row, col = shutter.noise_row, shutter.noise_col
        noise = self._noise_bank[row : row + self.height, col : col + self.width]
        spread = np.sqrt(np.maximum(frame, 0.0))  # noise * (read + shot * sqrt(max(frame, 0))), in place
        spread *= self._shot_noise
        spread += self._read_noise
        spread *= noise
        frame += spread
        np.clip(frame, 0.0, 255.0, out=frame)
        return np.asarray(cv2.LUT(frame.astype(np.uint8), self._curve), dtype=np.uint8)

    @staticmethod
    def _smear(rng: np.random.Generator) -> npt.NDArray[np.float32]:
        """A normalised line kernel of random length, mostly horizontal (the robot yaws and bounces)."""
        length = rng.uniform(1.5, _BLUR_MAX_PX)
        angle = rng.normal(0.0, 0.3)
        size = 2 * math.ceil(length / 2) + 1
        kernel = np.zeros((size, size), dtype=np.float32)
        half = size // 2
        dx, dy = 0.5 * length * math.cos(angle), 0.5 * length * math.sin(angle)
        ends = np.round(16 * np.array([[half - dx, half - dy], [half + dx, half + dy]])).astype(np.int32)
        cv2.line(kernel, tuple(ends[0]), tuple(ends[1]), 1.0, 1, cv2.LINE_AA, 4)
        return np.asarray(kernel / max(float(kernel.sum()), 1e-6), dtype=np.float32)
