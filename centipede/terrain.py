"""Rough terrain: a seeded MuJoCo heightfield under the creature.

``heightfield(body, task)`` is None on the paper's flat floor
(``task.terrain_amplitude`` 0) and otherwise the heights of a smooth random
surface: a grid of uniform random heights in [0, terrain_amplitude] every
``terrain_feature_size`` metres, drawn from ``terrain_seed``, interpolated
bicubically-smooth (cosine) onto cells a quarter of that size. It spans
the whole body at its start and the light with a margin, so a creature of
any length stands and walks on it; the floor geom ``floor`` becomes that
heightfield.
"""

from __future__ import annotations

import dataclasses
from typing import NamedTuple

import numpy as np

from centipede.config import BodySpec, TaskSpec, check_terrain

CELLS_PER_FEATURE = 4
MARGIN = 1.0  # m beyond the tail, the light and the sides
HALF_WIDTH = 1.0  # m either side of the body axis
BASE = 0.05  # m of solid below the lowest point


@dataclasses.dataclass(frozen=True)
class Heightfield:
  """What MJCF and MuJoCo need of the terrain.

  Attributes:
    heights: f64[nrow, ncol] in [0, 1] (fractions of the amplitude); row r
      is y = centre_y - half_y + r * cell, column c likewise in x.
    centre: (x, y) of the field's centre, m.
    half_size: (half length in x, half width in y), m.
    amplitude: the height of a 1 in ``heights``, m.
  """

  heights: np.ndarray
  centre: tuple[float, float]
  half_size: tuple[float, float]
  amplitude: float

  def height_at(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """The surface height, m, at points (x, y), bilinear between grid points
    as MuJoCo's heightfield is."""
    nrow, ncol = self.heights.shape
    u = (np.asarray(x) - self.centre[0] + self.half_size[0]) / (
        2 * self.half_size[0]) * (ncol - 1)
    v = (np.asarray(y) - self.centre[1] + self.half_size[1]) / (
        2 * self.half_size[1]) * (nrow - 1)
    c0 = np.clip(np.floor(u).astype(int), 0, ncol - 2)
    r0 = np.clip(np.floor(v).astype(int), 0, nrow - 2)
    fu, fv = np.clip(u - c0, 0, 1), np.clip(v - r0, 0, 1)
    h = self.heights
    top = h[r0, c0] * (1 - fu) + h[r0, c0 + 1] * fu
    bottom = h[r0 + 1, c0] * (1 - fu) + h[r0 + 1, c0 + 1] * fu
    return self.amplitude * (top * (1 - fv) + bottom * fv)


def _smooth_noise(rng: np.random.Generator, n_coarse: tuple[int, int],
                  n_fine: tuple[int, int]) -> np.ndarray:
  """f64[n_fine] in [0, 1]: uniform random values on an n_coarse grid,
  interpolated with cosine weights (smooth at the grid points)."""
  coarse = rng.uniform(0.0, 1.0, n_coarse)

  def axis(n_out: int, n_in: int):
    position = np.linspace(0, n_in - 1, n_out)
    low = np.minimum(np.floor(position).astype(int), n_in - 2)
    weight = (1 - np.cos(np.pi * (position - low))) / 2
    return low, weight

  rows, row_w = axis(n_fine[0], n_coarse[0])
  cols, col_w = axis(n_fine[1], n_coarse[1])
  left = coarse[rows][:, cols] * (1 - col_w) + coarse[rows][:, cols + 1] * col_w
  right = (coarse[rows + 1][:, cols] * (1 - col_w)
           + coarse[rows + 1][:, cols + 1] * col_w)
  return left * (1 - row_w[:, None]) + right * row_w[:, None]


def heightfield(body: BodySpec, task: TaskSpec) -> Heightfield | None:
  """The task's terrain for this body, or None for the flat floor.

  Raises:
    ValueError: if the body cannot touch a heightfield in MJX (the
      ellipsoid torso proxy).
  """
  check_terrain(body, task)
  if task.terrain_amplitude == 0:
    return None
  x_min = -body.n_segments * body.segment_spacing - MARGIN
  x_max = task.light_distance + MARGIN
  half_size = ((x_max - x_min) / 2, HALF_WIDTH)
  feature = task.terrain_feature_size
  cell = feature / CELLS_PER_FEATURE
  n_fine = (int(np.ceil(2 * half_size[1] / cell)) + 1,
            int(np.ceil(2 * half_size[0] / cell)) + 1)
  n_coarse = (max(2, int(np.ceil(2 * half_size[1] / feature)) + 1),
              max(2, int(np.ceil(2 * half_size[0] / feature)) + 1))
  rng = np.random.default_rng(task.terrain_seed)
  return Heightfield(heights=_smooth_noise(rng, n_coarse, n_fine),
                     centre=((x_min + x_max) / 2, 0.0), half_size=half_size,
                     amplitude=task.terrain_amplitude)


def mjcf_asset(field: Heightfield) -> str:
  """The <hfield> asset element."""
  nrow, ncol = field.heights.shape
  return (f'<hfield name="terrain" nrow="{nrow}" ncol="{ncol}" '
          f'size="{field.half_size[0]:.9g} {field.half_size[1]:.9g} '
          f'{field.amplitude:.9g} {BASE:.9g}"/>')


# A floor contact whose normal leans more than this from the vertical on
# a flat floor is an artefact of the floor's geometry.
TILTED_DEG = 5.0


class FloorContacts(NamedTuple):
  """How the feet touch the floor over a recorded trial: per_foot (the
  mean number of contacts of a foot that touches it), tilted_share (the
  share of floor contacts whose normal leans more than TILTED_DEG from the
  vertical)."""

  per_foot: float
  tilted_share: float


def floor_contacts(model, qpos: np.ndarray) -> FloorContacts:
  """``FloorContacts`` of the positions qpos f[T, nq] of a trial in model
  (an MjModel whose floor geom is named 'floor'): each step's contacts
  from C MuJoCo's collision of those positions. A plane gives a foot one
  contact, along the vertical; a heightfield is a union of triangular
  prisms, and a foot near an inner edge of its triangles touches several,
  some through their side walls."""
  import mujoco
  data = mujoco.MjData(model)
  floor = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, 'floor')
  per_foot, tilted, total = [], 0, 0
  upright = np.cos(np.radians(TILTED_DEG))
  for row in np.asarray(qpos, float):
    data.qpos[:] = row
    mujoco.mj_kinematics(model, data)
    mujoco.mj_collision(model, data)
    contacts = data.contact
    pair = np.stack([contacts.geom1, contacts.geom2], axis=-1)
    on_floor = (pair == floor).any(axis=-1)
    touching = pair[on_floor]
    feet = np.where(touching[:, 0] == floor, touching[:, 1], touching[:, 0])
    per_foot += np.unique(feet, return_counts=True)[1].tolist()
    total += int(on_floor.sum())
    tilted += int((np.abs(contacts.frame[on_floor, 2]) < upright).sum())
  return FloorContacts(float(np.mean(per_foot)) if per_foot else 0.0,
                       tilted / total if total else 0.0)
