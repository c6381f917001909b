"""``python -m centipede.view`` for real: MuJoCo's viewer in a window on a
virtual X screen (Debian's Xvfb), two screenshots of it a second apart.

Xvfb writes its screen to a file (``-fbdir``, X's XWD format), which the
test reads: no screenshot tool is needed. Without Xvfb the screen test is
skipped, unless CENTIPEDE_REQUIRE_XVFB is set (``.ci/run`` sets it after
installing Xvfb, so that CI cannot skip it).
"""

import os
import pathlib
import shutil
import struct
import subprocess
import sys
import time

import mujoco
import numpy as np
import pytest

from centipede import body as body_lib
from centipede import render
from centipede import rundir
from centipede.config import BodySpec, RunConfig, TaskSpec

BASELINE = pathlib.Path(__file__).parents[1] / 'experiments' / 'paper_baseline'
WIDTH, HEIGHT = 640, 480


def read_xwd(path: pathlib.Path) -> np.ndarray:
  """u8[H, W, 3] RGB of an XWD file of a 24-bit TrueColor screen (what
  Xvfb -fbdir writes)."""
  raw = path.read_bytes()
  header = struct.unpack('>25I', raw[:100])
  header_size, width, height = header[0], header[4], header[5]
  bits_per_pixel, bytes_per_line, n_colors = header[11], header[12], header[19]
  assert bits_per_pixel == 32, bits_per_pixel
  pixels = np.frombuffer(raw, np.uint8, count=bytes_per_line * height,
                         offset=header_size + 12 * n_colors)
  pixels = pixels.reshape(height, bytes_per_line)[:, :4 * width]
  return pixels.reshape(height, width, 4)[..., 2::-1]  # BGRX -> RGB


def torso_pixels(image: np.ndarray) -> int:
  """How many pixels show the torsos' orange (material 'torso', lit)."""
  r, g, b = (image[..., i].astype(int) for i in range(3))
  return int(np.sum((r > 120) & (r > g + 30) & (g > b + 20)))


@pytest.fixture(scope='module')
def screen(tmp_path_factory):
  """(DISPLAY, framebuffer file) of a fresh Xvfb; stopped afterwards."""
  if shutil.which('Xvfb') is None:
    if os.environ.get('CENTIPEDE_REQUIRE_XVFB'):
      pytest.fail('Xvfb is missing but CENTIPEDE_REQUIRE_XVFB is set')
    pytest.skip('needs Xvfb (Debian: apt-get install xvfb)')
  fbdir = tmp_path_factory.mktemp('xvfb')
  read_end, write_end = os.pipe()
  server = subprocess.Popen(
      ['Xvfb', '-displayfd', str(write_end), '-screen', '0',
       f'{WIDTH}x{HEIGHT}x24', '-fbdir', str(fbdir), '-nolisten', 'tcp'],
      pass_fds=(write_end,), stdout=subprocess.DEVNULL,
      stderr=subprocess.DEVNULL)
  os.close(write_end)
  with os.fdopen(read_end) as pipe:
    display = pipe.readline().strip()  # Xvfb prints it once it is ready
  assert display.isdigit(), 'Xvfb did not start'
  yield f':{display}', fbdir / 'Xvfb_screen0'
  server.terminate()
  server.wait(timeout=30)


@pytest.fixture(scope='module')
def shots(screen, tmp_path_factory):
  """Two screenshots, a second apart, of the viewer playing a 2-segment
  run of the paper baseline's genome (which wheels forward), replayed in
  the engine c: the window is the subject, not MJX's compile."""
  display, framebuffer = screen
  run_dir = tmp_path_factory.mktemp('run')
  rundir.write_config(run_dir, RunConfig(
      body=BodySpec(n_segments=2, engine='c'), task=TaskSpec(n_steps=300)))
  rundir.save_best_genome(run_dir, np.load(BASELINE / rundir.BEST_GENOME))
  env = {**os.environ, 'DISPLAY': display}
  env.pop('MUJOCO_GL', None)  # the viewer's own GLFW, on the X screen
  viewer = subprocess.Popen(
      [sys.executable, '-m', 'centipede.view', str(run_dir), '--loops', '20'],
      env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
  try:
    # The replay runs first (seconds on a busy machine); the window shows
    # the creature once it plays.
    deadline = time.monotonic() + 600
    while torso_pixels(read_xwd(framebuffer)) == 0:
      assert viewer.poll() is None, viewer.communicate()
      assert time.monotonic() < deadline, 'the viewer never showed the body'
      time.sleep(0.5)
    time.sleep(1.0)  # let the window settle past its first frames
    first = read_xwd(framebuffer).copy()
    time.sleep(1.0)
    second = read_xwd(framebuffer).copy()
    assert viewer.poll() is None, viewer.communicate()
  finally:
    viewer.terminate()
    viewer.communicate(timeout=60)
  return first, second


@pytest.mark.slow
def test_the_viewer_shows_the_creature_moving_on_a_real_screen(shots):
  first, second = shots
  for image in shots:
    assert image.shape == (HEIGHT, WIDTH, 3)
    assert image.std() > 10  # not blank
    assert torso_pixels(image) > 50  # the creature's colour, in both
  changed = np.any(first != second, axis=-1).mean()
  assert changed > 0.001, changed  # the motion plays


def test_the_camera_follows_the_creature():
  compiled = body_lib.compile_body(BodySpec(n_segments=2))
  model, data = compiled.model, mujoco.MjData(compiled.model)
  camera = render.follow_camera(compiled, mujoco.MjvCamera())
  light = np.array([3.0, 0.0, 0.0])
  mujoco.mj_kinematics(model, data)
  render.aim(camera, compiled, data, light)
  before = camera.lookat.copy()
  data.qpos[0] += 1.0  # the whole creature 1 m ahead
  mujoco.mj_kinematics(model, data)
  render.aim(camera, compiled, data, light)
  # The view keeps 30 % of the way to the light ahead of the body: it moves
  # 0.7 m of the body's 1 m.
  np.testing.assert_allclose(camera.lookat - before, [0.7, 0.0, 0.0],
                             atol=1e-9)
  assert camera.type == mujoco.mjtCamera.mjCAMERA_FREE
