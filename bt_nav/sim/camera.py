"""A forward-looking camera: RGB frames and the ground-truth road mask, from the world and its scene.

The ground plane maps to the image by a homography, so one `cv2.warpPerspective` of the world's
ground texture (`bt_nav.sim.ground_texture`: colours varying across the park, kerbs, joints and the
fixed sun's shadows) gives the ground out to the horizon, and one of the terrain-id raster gives the
mask. Distance haze fades the ground into a hazy sky above a distant tree line. The scene's standing
objects (`bt_nav.sim.scene`: trees, lamp posts, benches, bins, walls and people) are drawn over it in
perspective, far to near, and the road they hide is not road in the mask. Finally `bt_nav.sim.lens`
applies exposure, white balance, motion blur, noise and a tone curve. Per-camera settings (people,
haze, shadow strength, lens) come from the camera's seed, so a road segmenter trained on these
frames must generalise rather than match colours.

`capture` takes a frame (the pose and the lens's per-frame draws) and hands back the call that renders
it, so a simulation renders only the frames something looks at: a frame's pixels do not depend on
whether the frames before it were rendered.

Frame conventions: pixel (row v, column u), row 0 at the top; the camera looks along the robot's
heading, ``height_m`` above the ground, pitched down by ``pitch_deg``; ``fov_deg`` is horizontal.
"""

from __future__ import annotations

import functools
import math
import zlib
from collections.abc import Callable

import cv2
import numpy as np
import numpy.typing as npt

from bt_nav.sim.ground_texture import world_ground
from bt_nav.sim.lens import Lens, Shutter
from bt_nav.sim.scene import Primitives, box_corners, place_people, shadow_polygons, world_objects, world_sun
from bt_nav.sim.world import SUBPIXEL_BITS, FloatArray, Pose, World

Image = npt.NDArray[np.uint8]
Mask = npt.NDArray[np.bool_]
Frame = npt.NDArray[np.float32]
Develop = Callable[[], tuple[Image, Mask]]
"""Renders one taken frame: its RGB image and road mask."""

_HAZE_M = 70.0  # distance at which haze hides 63 % of the scene (assumed hazy coastal air)
_NEAR_M = 0.15  # objects nearer the lens than this are not drawn
_DRAW_RANGE_M = 60.0  # objects and shadows farther than this are lost in the haze and not drawn
_TREELINE = np.array([62.0, 84.0, 60.0], dtype=np.float32)
_SKY = np.array([150.0, 182.0, 228.0], dtype=np.float32)
_SCALE = float(1 << SUBPIXEL_BITS)


class Camera:
    """A pinhole camera on the robot, rendering the world's ground and scene.

    Args:
        world: The world to look at.
        width: Image width, pixels (160 like the robot's stream).
        height: Image height, pixels.
        fov_deg: Horizontal field of view, degrees (assumed: a phone's main camera is ~60-70 deg).
        height_m: Lens height above the ground, metres (assumed: phone on a small RC base).
        pitch_deg: Downward tilt of the optical axis, degrees.
        max_range_m: The road mask counts paving up to this far, metres (the ground is drawn beyond).
        seed: Seed of the people, the haze, the shadows' strength and the lens.
        people_per_km: People standing on or beside the sidewalks, per kilometre of path.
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
        people_per_km: float = 40.0,
    ) -> None:
        self.world = world
        self.width, self.height = width, height
        self.height_m = height_m
        self.pitch_rad = math.radians(pitch_deg)
        self.focal_px = (width / 2.0) / math.tan(math.radians(fov_deg) / 2.0)
        self.np_random = rng = np.random.default_rng(seed)
        self._texture = world_ground(world)
        self.sun = world_sun(world)
        people = place_people(world, rng, people_per_km)
        self.objects: Primitives = world_objects(world) + people
        self._box_corners = np.array([box_corners(box) for box in self.objects.boxes]).reshape(-1, 8, 3)
        self._people_shadows = _grouped(shadow_polygons(people, self.sun))
        self.shadow_strength = float(rng.uniform(0.3, 0.65))
        self.haze = np.array([205.0, 208.0, 212.0], dtype=np.float32) * np.float32(rng.uniform(0.8, 1.1))
        u, v = np.meshgrid(np.arange(width, dtype=float), np.arange(height, dtype=float))
        self._x = (u - (width - 1) / 2.0) / self.focal_px
        self._y = (v - (height - 1) / 2.0) / self.focal_px
        self._horizon_setup(max_range_m)
        self.lens = Lens(rng, height, width)

    def _horizon_setup(self, max_range_m: float) -> None:
        """Per-pixel ground distance, haze, sky colours and the tree line's lookup (fixed per camera)."""
        s = self._y * math.cos(self.pitch_rad) + math.sin(self.pitch_rad)
        along = math.cos(self.pitch_rad) - self._y * math.sin(self.pitch_rad)
        horizontal = np.hypot(self._x, along)
        self._below = s > 0
        self._sky_rows = int(np.count_nonzero(~self._below[:, 0]))
        """Rows above the horizon (the camera does not roll, so the horizon is a row boundary)."""
        with np.errstate(divide="ignore"):
            distance = np.where(
                self._below, self.height_m * horizontal / np.where(self._below, s, 1.0), np.inf
            )
        self._ground = np.asarray(distance <= max_range_m, dtype=np.bool_)
        self._haze_weight = (1.0 - np.exp(-distance / _HAZE_M)).astype(np.float32)[:, :, None]
        self._sky_elevation = np.arctan2(-s, horizontal)[~self._below]
        self._sky_azimuth_deg = np.degrees(np.arctan2(self._x, along))[~self._below]
        up = np.clip(self._sky_elevation / 0.3, 0.0, 1.0)[:, None].astype(np.float32)
        self._sky = self.haze * (1.0 - up) + _SKY * up
        self._treeline_colour = 0.55 * _TREELINE + 0.45 * self.haze
        rng = np.random.default_rng(zlib.crc32(f"{self.world.name}/treeline".encode()))
        azimuth = np.radians(np.arange(720) / 2.0)
        k = np.arange(1, 40)[:, None]
        amplitude = rng.uniform(0.0, 0.012, size=(len(k), 1)) / np.sqrt(k)
        phase = rng.uniform(0.0, 2.0 * math.pi, size=(len(k), 1))
        self._treeline = 0.004 + np.sum(amplitude * (1.0 + np.sin(k * azimuth + phase)), axis=0)

    def ground_points(self, pose: Pose) -> tuple[FloatArray, FloatArray, Mask]:
        """Where each pixel's ray meets the ground, by ray casting (independent of the warp).

        Args:
            pose: The robot's pose.

        Returns:
            East and north metres per pixel (H x W) and whether the pixel sees ground in mask range.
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
        """Take and render one frame.

        Args:
            pose: The robot's pose (the camera looks along its heading).

        Returns:
            The RGB image (H x W x 3, uint8) and the road mask (H x W, bool): True where the pixel
            sees paved ground (terrain class ``sidewalk``) within range, not hidden by an object.
        """
        return self.capture(pose)()

    def capture(self, pose: Pose) -> Develop:
        """Take one frame at `pose` now; the call returned renders it.

        The lens's draws for the frame are taken now, so the call gives the pixels `render` would have
        given here, whenever and however many times it is called.
        """
        return functools.partial(self._develop, pose, self.lens.draw())

    def _develop(self, pose: Pose, shutter: Shutter) -> tuple[Image, Mask]:
        frame, occluded, ids = self._scene(pose)
        mask = (ids == self.world.sidewalk_id) & self._ground & (occluded == 0)
        return self.lens.develop(frame, shutter), np.asarray(mask, dtype=np.bool_)

    def occlusion(self, pose: Pose) -> Mask:
        """Where a standing object hides the ground (H x W bool); uses none of the camera's randomness."""
        _, occluded, _ = self._scene(pose)
        return np.asarray(occluded > 0, dtype=np.bool_)

    def _scene(self, pose: Pose) -> tuple[Frame, npt.NDArray[np.uint8], npt.NDArray[np.uint8]]:
        """Scene radiance (H x W x 3 float), the occluded pixels (uint8) and the terrain ids seen."""
        matrix = self.homography(pose)
        size = (self.width, self.height)
        raster = self.world.raster
        flags = cv2.WARP_INVERSE_MAP
        ids = cv2.warpPerspective(
            raster.ids, matrix, size, flags=cv2.INTER_NEAREST | flags,
            borderMode=cv2.BORDER_CONSTANT, borderValue=self.world.default_terrain_id,
        )  # fmt: skip
        ground = cv2.warpPerspective(
            self._texture, matrix, size, flags=cv2.INTER_LINEAR | flags, borderMode=cv2.BORDER_REPLICATE
        )
        light = np.ascontiguousarray(ground[:, :, 3], dtype=np.uint8)
        self._draw_people_shadows(light, pose)
        frame = np.empty((self.height, self.width, 3), dtype=np.float32)
        sky = self._sky_rows  # the rows above the horizon see only sky: shade and haze the rest
        frame[:sky] = self._sky_colours(pose).reshape(sky, self.width, 3)
        seen = frame[sky:]
        shade = 1.0 - np.float32(self.shadow_strength / 255.0) * (255.0 - light[sky:].astype(np.float32))
        np.multiply(ground[sky:, :, :3], shade[:, :, None], out=seen)
        seen += (self.haze - seen) * self._haze_weight[sky:]
        occluded = np.zeros((self.height, self.width), dtype=np.uint8)
        self._draw_objects(frame, occluded, pose)
        return frame, occluded, np.asarray(ids, dtype=np.uint8)

    def _sky_colours(self, pose: Pose) -> Frame:
        """Colours of the pixels above the horizon: hazy sky over a distant tree line fixed to the compass."""
        index = (np.rint((pose.heading_deg + self._sky_azimuth_deg) * 2.0).astype(np.intp)) % 720
        trees = self._sky_elevation < self._treeline[index]
        return np.where(trees[:, None], self._treeline_colour, self._sky).astype(np.float32)

    def _camera_coords(self, pose: Pose, points: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Image column, row and depth (metres along the optical axis) of east/north/up points (..., 3)."""
        psi = math.radians(pose.heading_deg)
        de, dn, dz = (
            points[..., 0] - pose.east_m,
            points[..., 1] - pose.north_m,
            points[..., 2] - self.height_m,
        )
        ahead = de * math.sin(psi) + dn * math.cos(psi)
        side = de * math.cos(psi) - dn * math.sin(psi)
        ct, st = math.cos(self.pitch_rad), math.sin(self.pitch_rad)
        depth = ahead * ct - dz * st
        safe = np.where(depth > _NEAR_M, depth, _NEAR_M)
        u = (self.width - 1) / 2.0 + self.focal_px * side / safe
        v = (self.height - 1) / 2.0 + self.focal_px * (-ahead * st - dz * ct) / safe
        return u, v, depth

    def _draw_people_shadows(self, light: npt.NDArray[np.uint8], pose: Pose) -> None:
        """The people's shadows (cast by the world's sun) into the warped sunlight channel."""
        for polygons, centres, block in self._people_shadows:
            gap = centres - (pose.east_m, pose.north_m)
            near = polygons[np.hypot(gap[:, 0], gap[:, 1]) < 0.5 * _DRAW_RANGE_M]
            u, v, depth = self._camera_coords(
                pose, np.concatenate([near, np.zeros((*near.shape[:2], 1))], axis=2)
            )
            drawn = list(_fixed(u, v)[(depth > _NEAR_M).all(axis=1)])
            cv2.fillPoly(light, drawn, round(255 * (1.0 - block)), cv2.LINE_8, SUBPIXEL_BITS)

    def _draw_objects(self, frame: Frame, occluded: npt.NDArray[np.uint8], pose: Pose) -> None:
        """Paint the standing objects far to near (painter's algorithm), marking the pixels they cover."""
        distances, shapes, colours = self._visible_shapes(pose)
        for k in np.argsort(-distances, kind="stable"):
            points, colour = shapes[k], tuple(colours[k].tolist())
            if points.ndim == 1:  # an ellipse: centre and semi-axes
                centre, axes = (int(points[0]), int(points[1])), (int(points[2]), int(points[3]))
                cv2.ellipse(frame, centre, axes, 0.0, 0.0, 360.0, colour, -1, cv2.LINE_8, SUBPIXEL_BITS)
                cv2.ellipse(occluded, centre, axes, 0.0, 0.0, 360.0, 1, -1, cv2.LINE_8, SUBPIXEL_BITS)
            else:
                cv2.fillConvexPoly(frame, points, colour, cv2.LINE_8, SUBPIXEL_BITS)
                cv2.fillConvexPoly(occluded, points, 1, cv2.LINE_8, SUBPIXEL_BITS)

    def _visible_shapes(self, pose: Pose) -> tuple[FloatArray, list[npt.NDArray[np.int32]], FloatArray]:
        """Distance, fixed-point image shape and hazed, sunlit colour of every object part in view.

        A shape is a polygon (N x 2) or an ellipse (centre u, v and semi-axes: 4 values).
        """
        objects = self.objects
        psi = math.radians(pose.heading_deg)
        ct, st = math.cos(self.pitch_rad), math.sin(self.pitch_rad)
        columns = objects.columns
        ahead = (columns[:, 0] - pose.east_m) * math.sin(psi) + (columns[:, 1] - pose.north_m) * math.cos(psi)
        top = np.minimum(columns[:, 4], self.height_m + (ahead * ct - _NEAR_M) / st)  # clipped at the lens
        visible = self._in_view(columns[:, :3], pose) & (top > columns[:, 3])
        shown, top = columns[visible], top[visible]
        edge = shown[:, 2:3] * np.array([math.cos(psi), -math.sin(psi)])
        quads = np.empty((len(shown), 4, 3))
        for corner, (sign, high) in enumerate(((-1, False), (1, False), (1, True), (-1, True))):
            quads[:, corner, :2] = shown[:, :2] + sign * edge
            quads[:, corner, 2] = top if high else shown[:, 3]
        u, v, _ = self._camera_coords(pose, quads)
        shapes = list(_fixed(u, v))
        places, rgbs = [shown[:, :2]], [shown[:, 5:8]]
        blobs = objects.blobs
        u, v, depth = self._camera_coords(pose, blobs[:, :3])
        keep = self._in_view(blobs[:, [0, 1, 3]], pose) & (depth > _NEAR_M + blobs[:, 3])
        axes = self.focal_px * blobs[keep, 3:5] / depth[keep, None]
        shapes += list(np.rint(np.column_stack([u[keep], v[keep], axes]) * _SCALE).astype(np.int32))
        places.append(blobs[keep, :2])
        rgbs.append(blobs[keep, 5:8])
        boxes = objects.boxes
        for i in np.flatnonzero(self._in_view(boxes[:, :3], pose)):
            u, v, depth = self._camera_coords(pose, self._box_corners[i])
            if (depth > _NEAR_M).all():
                hull = np.asarray(
                    cv2.convexHull(np.stack([u, v], axis=1).astype(np.float32)), dtype=float
                ).reshape(-1, 2)
                shapes.append(_fixed(hull[:, 0], hull[:, 1]))
                places.append(boxes[i : i + 1, :2])
                rgbs.append(boxes[i : i + 1, 7:10])
        distances, colours = self._paint(pose, np.concatenate(places), np.concatenate(rgbs))
        return distances, shapes, colours

    def _in_view(self, places: FloatArray, pose: Pose) -> npt.NDArray[np.bool_]:
        """Which objects (rows of east, north, size) may show: ahead, in the field of view, in range."""
        psi = math.radians(pose.heading_deg)
        de, dn, size = places[:, 0] - pose.east_m, places[:, 1] - pose.north_m, places[:, 2]
        ahead = de * math.sin(psi) + dn * math.cos(psi)
        side = de * math.cos(psi) - dn * math.sin(psi)
        half_width = (self.width / 2.0 + 2.0) / self.focal_px
        return np.asarray(
            (ahead > -size)
            & (np.abs(side) < ahead * half_width + 1.5 * size)
            & (np.hypot(de, dn) < _DRAW_RANGE_M),
            dtype=np.bool_,
        )

    def _paint(self, pose: Pose, places: FloatArray, rgbs: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Distances to object parts and their colours: darker on the side away from the sun, then hazed."""
        gap = places - (pose.east_m, pose.north_m)
        distance = np.hypot(gap[:, 0], gap[:, 1])
        facing = np.cos(np.arctan2(gap[:, 0], gap[:, 1]) - math.radians(self.sun.azimuth_deg))
        lit = 1.0 - self.shadow_strength * 0.6 * (1.0 + facing) / 2.0
        haze = (1.0 - np.exp(-distance / _HAZE_M))[:, None]
        return distance, rgbs * lit[:, None] * (1.0 - haze) + self.haze * haze


def _fixed(u: FloatArray, v: FloatArray) -> npt.NDArray[np.int32]:
    """Image points (u and v of shape (..., N)) as cv2 fixed-point vertices (..., N, 2)."""
    return np.rint(np.stack([u, v], axis=-1) * _SCALE).astype(np.int32)


def _grouped(polygons: list[tuple[FloatArray, float]]) -> list[tuple[FloatArray, FloatArray, float]]:
    """Polygons of one vertex count and one darkness stacked (K, N, 2), with centres (K, 2), for drawing."""
    groups: dict[tuple[int, float], list[FloatArray]] = {}
    for polygon, block in polygons:
        groups.setdefault((len(polygon), block), []).append(polygon)
    stacked = [(np.stack(group), block) for (_, block), group in groups.items()]
    return [(group, group.mean(axis=1), block) for group, block in stacked]
