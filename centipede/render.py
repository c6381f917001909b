"""A video of a trial, rendered offscreen with MuJoCo's renderer.

The trial's recorded ``qpos`` is replayed in C MuJoCo (kinematics only, no
simulation), the camera following the creature, the light drawn as a yellow
sphere. On a machine without a screen set ``MUJOCO_GL=egl`` (or osmesa).
Writing MP4 needs imageio with imageio-ffmpeg, GIF imageio alone
(the ``viz`` extra, ``centipede.extras``).
"""

from __future__ import annotations

import pathlib
import warnings

import mujoco
import numpy as np

from centipede import body as body_lib
from centipede import extras
from centipede import trial
from centipede.config import RunConfig

LIGHT_RADIUS = 0.06
LIGHT_RGBA = np.array([1.0, 0.85, 0.1, 1.0], np.float32)
# Frames per second of a trial's video (as near as a whole number of
# control steps per frame allows).
VIDEO_FPS = 30.0


def _imageio():
  return extras.require('imageio.v2', 'writing the video')


def add_light_marker(scene: mujoco.MjvScene, position: np.ndarray) -> None:
  """Adds the light, a yellow sphere at ``position`` (3,), to the scene's
  geoms (if it has room)."""
  if scene.ngeom >= scene.maxgeom:
    return
  mujoco.mjv_initGeom(scene.geoms[scene.ngeom], mujoco.mjtGeom.mjGEOM_SPHERE,
                      np.full(3, LIGHT_RADIUS), np.asarray(position, float),
                      np.eye(3).ravel(), LIGHT_RGBA)
  scene.ngeom += 1


def render_frames(compiled: body_lib.CompiledBody, qpos: np.ndarray,
                  light: np.ndarray, every: int = 2, height: int = 360,
                  width: int = 640) -> np.ndarray:
  """u8[F, height, width, 3]: every ``every``-th row of qpos f[T, nq] drawn
  from a camera that follows the torsos' centre, the light at ``light``
  (3,) shown as a sphere. ``compiled`` is the trial's model (its terrain
  included); this changes only its offscreen buffer size."""
  model = compiled.model
  model.vis.global_.offwidth = max(model.vis.global_.offwidth, width)
  model.vis.global_.offheight = max(model.vis.global_.offheight, height)
  data = mujoco.MjData(model)
  camera = follow_camera(compiled, mujoco.MjvCamera())
  frames = []
  with mujoco.Renderer(model, height, width) as renderer:
    for row in qpos[::every]:
      data.qpos[:] = row
      mujoco.mj_kinematics(model, data)
      aim(camera, compiled, data, light)
      renderer.update_scene(data, camera)
      add_light_marker(renderer.scene, light)
      frames.append(renderer.render())
  return np.stack(frames)


def follow_camera(compiled: body_lib.CompiledBody,
                  camera: mujoco.MjvCamera) -> mujoco.MjvCamera:
  """Sets ``camera`` (a free one: the offscreen renderer's, or the
  viewer's) to the view that follows the creature: from behind and to the
  right, looking ahead (+x) toward the light, far enough back for the whole
  body. Returns it; ``aim`` then moves it with the creature."""
  spec = compiled.spec
  camera.type = mujoco.mjtCamera.mjCAMERA_FREE
  camera.azimuth, camera.elevation = 45.0, -25.0
  camera.distance = 1.2 + 1.3 * spec.n_segments * spec.segment_spacing
  return camera


def aim(camera: mujoco.MjvCamera, compiled: body_lib.CompiledBody,
        data: mujoco.MjData, light: np.ndarray) -> None:
  """Points the camera a little ahead of the torsos' centre in ``data``
  (after kinematics), toward the light at ``light`` (3,)."""
  centre = data.xpos[compiled.torso_bodies].mean(axis=0)
  camera.lookat[:] = centre + 0.3 * (np.asarray(light) - centre)


def write_video(frames: np.ndarray, path: pathlib.Path, fps: float) -> None:
  """Writes u8[F, H, W, 3] frames as an MP4 (H.264) or a GIF, by the
  path's suffix."""
  path = pathlib.Path(path)
  suffix = path.suffix.lower()
  if suffix not in ('.gif', '.mp4'):
    raise ValueError(f'video must be .mp4 or .gif, got {path.name!r}')
  imageio = _imageio()
  with warnings.catch_warnings():
    # imageio-ffmpeg starts ffmpeg as a subprocess; JAX warns of any fork.
    warnings.filterwarnings('ignore', 'os.fork', RuntimeWarning)
    if suffix == '.gif':
      imageio.mimsave(path, list(frames), duration=1000 / fps, loop=0)
    else:
      imageio.mimsave(path, list(frames), fps=fps, codec='libx264',
                      quality=6, macro_block_size=8)


def scene(config: RunConfig) -> tuple[body_lib.CompiledBody, np.ndarray]:
  """What a replay of ``config``'s trial is drawn in: its compiled body (on
  its task's terrain) and the light's position (3,) for its settled start."""
  setup = trial.build_setup(config.body, config.task)
  return setup.compiled, setup.light_position


def write_trial_video(config: RunConfig, qpos: np.ndarray,
                      path: pathlib.Path, fps: float = VIDEO_FPS,
                      height: int = 360, width: int = 640) -> None:
  """Writes the replayed trial of ``config`` (its body and task; ``qpos``
  f[T, nq], one row per control step) as an MP4 or GIF at ``path``, at
  the rate nearest ``fps`` that shows a whole number of control steps per
  frame, ``height`` x ``width`` pixels."""
  dt = config.body.control_dt
  every = max(1, round(1 / (dt * fps)))
  compiled, light = scene(config)
  frames = render_frames(compiled, qpos, light, every, height, width)
  write_video(frames, path, 1 / (every * dt))
