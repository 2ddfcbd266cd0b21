"""A forward-looking camera: RGB frames and the ground-truth road mask from the ground plane.

Each frame is a perspective view of the world's top-down raster: the ground plane maps to the image
by a homography, so one `cv2.warpPerspective` of a colour texture gives the picture and one of the
terrain-id raster gives the mask. Above the horizon (and beyond ``max_range_m``) is sky. Lighting,
colour cast, shadows and sensor noise vary per frame, drawn from the camera's own seeded
generator, so a road segmenter trained on these frames must generalise rather than match colours.

Frame conventions: pixel (row v, column u), row 0 at the top; the camera looks along the robot's
heading, ``height_m`` above the ground, pitched down by ``pitch_deg``; ``fov_deg`` is horizontal.
"""

from __future__ import annotations

import itertools
import math
import zlib
from functools import lru_cache

import cv2
import numpy as np
import numpy.typing as npt

from bt_nav.sim.world import SUBPIXEL_BITS, FloatArray, Pose, World

Image = npt.NDArray[np.uint8]
Mask = npt.NDArray[np.bool_]

# Base colours (RGB) by terrain class name; other names get _OTHER.
_PALETTE: dict[str, tuple[int, int, int]] = {
    "sidewalk": (168, 166, 160),
    "grass": (78, 124, 52),
    "rough": (122, 98, 68),
    "slope": (98, 122, 60),
}
_OTHER = (110, 110, 90)
_SKY = np.array([170.0, 200.0, 235.0], dtype=np.float32)
_JOINT_SPACING_M = 1.5  # expansion joints across concrete sidewalks
_TEXTURE_TILE = 256
_SENSOR_NOISE = 4.0  # per-pixel sensor noise, standard deviation in 8-bit levels (assumed)


class Camera:
    """A pinhole camera on the robot, rendering from a world's ground raster.

    Args:
        world: The world to look at.
        width: Image width, pixels (160 like the robot's stream).
        height: Image height, pixels.
        fov_deg: Horizontal field of view, degrees (assumed: a phone's main camera is ~60-70 deg).
        height_m: Lens height above the ground, metres (assumed: phone on a small RC base).
        pitch_deg: Downward tilt of the optical axis, degrees.
        max_range_m: Ground farther than this is drawn as sky/haze and is not road, metres.
        seed: Seed for the per-frame lighting, shadows and noise.
    """

    def __init__(
        self,
        world: World,
        width: int = 160,
        height: int = 120,
        fov_deg: float = 60.0,
        height_m: float = 0.3,
        pitch_deg: float = 15.0,
        max_range_m: float = 25.0,
        seed: int | None = None,
    ) -> None:
        self.world = world
        self.width, self.height = width, height
        self.height_m = height_m
        self.pitch_rad = math.radians(pitch_deg)
        self.focal_px = (width / 2.0) / math.tan(math.radians(fov_deg) / 2.0)
        self.np_random = np.random.default_rng(seed)
        self._texture = _world_texture(world)
        u, v = np.meshgrid(np.arange(width, dtype=float), np.arange(height, dtype=float))
        self._x = (u - (width - 1) / 2.0) / self.focal_px
        self._y = (v - (height - 1) / 2.0) / self.focal_px
        self._ground = self._ground_visible(max_range_m)
        self._sky_rows = _sky_gradient(height, width)
        self._noise_bank = self.np_random.normal(0.0, _SENSOR_NOISE, size=(2 * height, 2 * width, 3)).astype(
            np.float32
        )

    def _ground_visible(self, max_range_m: float) -> Mask:
        s = self._y * math.cos(self.pitch_rad) + math.sin(self.pitch_rad)
        forward = math.cos(self.pitch_rad) - self._y * math.sin(self.pitch_rad)
        horizontal = np.hypot(self._x, forward)
        with np.errstate(divide="ignore"):
            reach = np.where(s > 0, self.height_m * horizontal / s, np.inf)
        return np.asarray(reach <= max_range_m, dtype=np.bool_)

    def ground_points(self, pose: Pose) -> tuple[FloatArray, FloatArray, Mask]:
        """Where each pixel's ray meets the ground, by ray casting (independent of the warp).

        Args:
            pose: The robot's pose.

        Returns:
            East and north metres per pixel (H x W) and whether the pixel sees ground in range.
        """
        psi = math.radians(pose.heading_deg)
        fwd = (math.sin(psi), math.cos(psi))
        right = (math.cos(psi), -math.sin(psi))
        s = self._y * math.cos(self.pitch_rad) + math.sin(self.pitch_rad)
        along = math.cos(self.pitch_rad) - self._y * math.sin(self.pitch_rad)
        t = self.height_m / np.where(self._ground, s, 1.0)
        east = pose.east_m + t * (self._x * right[0] + along * fwd[0])
        north = pose.north_m + t * (self._x * right[1] + along * fwd[1])
        return east, north, self._ground

    def homography(self, pose: Pose) -> FloatArray:
        """3x3 matrix taking image pixel (u, v, 1) to raster pixel (col, row, 1), homogeneous."""
        psi, theta, h = math.radians(pose.heading_deg), self.pitch_rad, self.height_m
        fe, fn = math.sin(psi), math.cos(psi)
        re, rn = math.cos(psi), -math.sin(psi)
        ce, cn = pose.east_m, pose.north_m
        ct, st = math.cos(theta), math.sin(theta)
        image_to_ground = np.array(
            [
                [h * re, -h * fe * st + ce * ct, h * fe * ct + ce * st],
                [h * rn, -h * fn * st + cn * ct, h * fn * ct + cn * st],
                [0.0, ct, st],
            ]
        )
        f = self.focal_px
        cx, cy = (self.width - 1) / 2.0, (self.height - 1) / 2.0
        pixel_to_ray = np.array([[1 / f, 0.0, -cx / f], [0.0, 1 / f, -cy / f], [0.0, 0.0, 1.0]])
        result: FloatArray = self.world.raster.grid.metres_to_pixels @ image_to_ground @ pixel_to_ray
        return result

    def render(self, pose: Pose) -> tuple[Image, Mask]:
        """Render one frame.

        Args:
            pose: The robot's pose (the camera looks along its heading).

        Returns:
            The RGB image (H x W x 3, uint8) and the road mask (H x W, bool): True where the pixel
            sees paved ground (terrain class ``sidewalk``) within range.
        """
        matrix = self.homography(pose)
        size = (self.width, self.height)
        raster = self.world.raster
        ids = cv2.warpPerspective(
            raster.ids,
            matrix,
            size,
            flags=cv2.INTER_NEAREST | cv2.WARP_INVERSE_MAP,
            borderMode=cv2.BORDER_CONSTANT,
            borderValue=self.world.default_terrain_id,
        )
        mask = np.asarray((ids == self.world.sidewalk_id) & self._ground, dtype=np.bool_)
        ground = cv2.warpPerspective(
            self._texture,
            matrix,
            size,
            flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
            borderMode=cv2.BORDER_REPLICATE,
        )
        return self._light(np.asarray(ground, dtype=np.uint8)), mask

    def _light(self, ground: Image) -> Image:
        rng = self.np_random
        gain = rng.uniform(0.65, 1.3) * rng.normal(1.0, 0.06, size=3)
        frame = ground.astype(np.float32) * gain.astype(np.float32)
        frame *= self._shadows()[:, :, None]
        sky = self._sky_rows * np.float32(rng.uniform(0.8, 1.1))
        frame = np.where(self._ground[:, :, None], frame, sky)
        row, col = int(rng.integers(0, self.height)), int(rng.integers(0, self.width))
        frame += self._noise_bank[row : row + self.height, col : col + self.width]
        return np.asarray(np.clip(frame, 0.0, 255.0), dtype=np.uint8)

    def _shadows(self) -> npt.NDArray[np.float32]:
        rng = self.np_random
        shade = np.ones((self.height, self.width), dtype=np.float32)
        for _ in range(int(rng.integers(0, 4))):
            centre = (int(rng.integers(0, self.width)), int(rng.integers(self.height // 4, self.height)))
            axes = (int(rng.integers(8, self.width // 2)), int(rng.integers(4, self.height // 4)))
            angle = float(rng.uniform(0.0, 180.0))
            cv2.ellipse(shade, centre, axes, angle, 0.0, 360.0, float(rng.uniform(0.45, 0.8)), -1)
        return shade


def _sky_gradient(height: int, width: int) -> npt.NDArray[np.float32]:
    """A sky that pales toward the horizon: (H, W, 3) float RGB."""
    fade = np.linspace(0.0, 1.0, height, dtype=np.float32)[:, None, None]
    white = np.float32(235.0)
    rows = _SKY[None, None, :] * (1.0 - 0.5 * fade) + white * 0.5 * fade
    return np.asarray(np.broadcast_to(rows, (height, width, 3)), dtype=np.float32)


@lru_cache(maxsize=4)
def _world_texture(world: World) -> Image:
    """The world's ground colours at raster resolution (H x W x 3 RGB), built once per world.

    Terrain base colours with large blotches and fine grain, concrete expansion joints across the
    sidewalks, and tree trunks and benches drawn dark. Seeded by the world's name, so every camera
    on a world sees the same ground.
    """
    ids = world.raster.ids
    rng = np.random.default_rng(zlib.crc32(world.name.encode()))
    palette = np.zeros((256, 3), dtype=np.uint8)
    for index, terrain in enumerate(world.terrain_classes):
        palette[index] = _PALETTE.get(terrain.name, _OTHER)
    noise = cv2.add(_blotches(ids.shape, rng), _grain(ids.shape, rng))
    channels = [cv2.add(cv2.LUT(ids, palette[:, c]), noise, dtype=cv2.CV_8U) for c in range(3)]
    texture = np.asarray(cv2.merge(channels), dtype=np.uint8)
    _draw_joints(texture, world)
    _draw_obstacles(texture, world)
    return texture


def _blotches(shape: tuple[int, int], rng: np.random.Generator) -> npt.NDArray[np.int16]:
    """Smooth brightness offsets (about +-18 levels) varying over a few metres."""
    coarse = rng.normal(0.0, 18.0, size=(shape[0] // 24 + 2, shape[1] // 24 + 2))
    smooth = cv2.resize(coarse.astype(np.float32), (shape[1], shape[0]), interpolation=cv2.INTER_CUBIC)
    return np.asarray(smooth, dtype=np.int16)


def _grain(shape: tuple[int, int], rng: np.random.Generator) -> npt.NDArray[np.int16]:
    """Per-cell brightness grain (about +-9 levels), tiled from one random patch."""
    tile = rng.normal(0.0, 9.0, size=(_TEXTURE_TILE, _TEXTURE_TILE)).astype(np.int16)
    reps = (shape[0] // _TEXTURE_TILE + 1, shape[1] // _TEXTURE_TILE + 1)
    return np.ascontiguousarray(np.tile(tile, reps)[: shape[0], : shape[1]])


def _draw_joints(texture: Image, world: World) -> None:
    grid = world.raster.grid
    for line, width in zip(world.sidewalk_polylines, world.sidewalk_widths_m, strict=True):
        for a, b in itertools.pairwise(line):
            length = float(np.hypot(*(b - a)))
            if length == 0.0:
                continue
            along = (b - a) / length
            across = np.array([-along[1], along[0]]) * (width / 2.0)
            for d in np.arange(_JOINT_SPACING_M / 2.0, length, _JOINT_SPACING_M):
                centre = a + along * d
                ends = grid.polygon_pixels(np.stack([centre - across, centre + across]))
                cv2.polylines(texture, [ends], False, (120, 118, 112), 1, cv2.LINE_8, SUBPIXEL_BITS)


def _draw_obstacles(texture: Image, world: World) -> None:
    grid = world.raster.grid
    for east, north, radius in world.obstacle_circles:
        centre = grid.polygon_pixels(np.array([[east, north]]))[0, 0]
        radius_px = round(radius / grid.resolution_m * (1 << SUBPIXEL_BITS))
        cv2.circle(
            texture, (int(centre[0]), int(centre[1])), radius_px, (70, 52, 36), -1, cv2.LINE_8, SUBPIXEL_BITS
        )
    for e1, n1, e2, n2, half in world.obstacle_segments:
        ends = grid.polygon_pixels(np.array([[e1, n1], [e2, n2]]))
        thickness = max(1, round(2 * half / grid.resolution_m))
        cv2.polylines(texture, [ends], False, (60, 48, 40), thickness, cv2.LINE_8, SUBPIXEL_BITS)
