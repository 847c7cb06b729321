"""Headless pictures of the cell: pybullet's TinyRenderer (CPU, no display, no OpenGL).

Rendering reads the world and never steps or changes it, so an episode filmed is the same episode
unfilmed (``tests/envs/test_render.py`` checks it). pybullet is loaded when a frame is first drawn,
so importing :class:`CameraSpec` costs nothing.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stiffrl.sim.units import Units


@dataclass(frozen=True)
class CameraSpec:
    """Where the camera looks from, in SI about a target point (the believed hole's top).

    :param width: image width (pixels).
    :param height: image height (pixels).
    :param distance_m: camera distance from the target (m).
    :param yaw_deg: azimuth about world z (deg).
    :param pitch_deg: elevation, negative looking down (deg).
    :param fov_deg: vertical field of view (deg).
    """

    width: int = 480
    height: int = 360
    distance_m: float = 0.09
    yaw_deg: float = 35.0
    pitch_deg: float = -25.0
    fov_deg: float = 40.0

    def __post_init__(self) -> None:
        if not (16 <= self.width <= 4096 and 16 <= self.height <= 4096):
            raise ValueError(f"camera image {self.width}×{self.height}: each side must be 16–4096 pixels")
        if not self.distance_m > 0:
            raise ValueError("camera distance must be positive")


#: Colours (RGBA) of the robot, the fixture (hole block, shaft, fixed gears) and the held part.
ROBOT_RGBA = (0.78, 0.78, 0.80, 1.0)
FIXTURE_RGBA = (0.35, 0.50, 0.68, 1.0)
PART_RGBA = (0.95, 0.55, 0.15, 1.0)


def _paint(client: int, part_body: int | None) -> None:
    """Colour the bodies by role (visual only: the world is rebuilt bare at every reset)."""
    from stiffrl.sim._bullet import p

    for i in range(p.getNumBodies(physicsClientId=client)):
        body = p.getBodyUniqueId(i, physicsClientId=client)
        rgba = ROBOT_RGBA if i == 0 else PART_RGBA if body == part_body else FIXTURE_RGBA
        for link in range(-1, p.getNumJoints(body, physicsClientId=client)):
            p.changeVisualShape(body, link, rgbaColor=rgba, physicsClientId=client)


def render_rgb(
    client: int, units: Units, target_m: np.ndarray, spec: CameraSpec, part_body: int | None = None
) -> np.ndarray:
    """One H×W×3 uint8 RGB frame of the world on ``client``, looking at ``target_m`` (SI).

    Args:
        client: the pybullet client of the cell.
        units: the cell's simulator units (the world may be built in millimetres).
        target_m: the point the camera looks at, world frame (m).
        spec: the camera.
        part_body: the held part's body (drawn orange; the robot grey, the fixture blue).
    """
    from stiffrl.sim._bullet import p

    _paint(client, part_body)
    s = units.length
    view = p.computeViewMatrixFromYawPitchRoll(
        cameraTargetPosition=[float(v) * s for v in target_m],
        distance=spec.distance_m * s,
        yaw=spec.yaw_deg,
        pitch=spec.pitch_deg,
        roll=0.0,
        upAxisIndex=2,
        physicsClientId=client,
    )
    proj = p.computeProjectionMatrixFOV(
        fov=spec.fov_deg,
        aspect=spec.width / spec.height,
        nearVal=0.01 * spec.distance_m * s,
        farVal=20.0 * spec.distance_m * s,
        physicsClientId=client,
    )
    _, _, rgba, _, _ = p.getCameraImage(
        spec.width,
        spec.height,
        viewMatrix=view,
        projectionMatrix=proj,
        lightDirection=[0.4, -0.6, 1.0],
        renderer=p.ER_TINY_RENDERER,
        physicsClientId=client,
    )
    img = np.asarray(rgba, dtype=np.uint8).reshape(spec.height, spec.width, 4)
    return np.ascontiguousarray(img[:, :, :3])
