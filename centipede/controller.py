"""The segment controller: one tanh MLP shared by every segment
(docs/spec.md §2).

The genome is one flat float32 vector, laid out as
W1 (I x H, row-major), b1 (H), W2 (H x 2, row-major), b2 (2), then, with the
clock oscillator, its frequency and lag genes. With the paper's I = 18 inputs
and H = 20 hidden units that is 422 genes. Segment i sees, for the segment in
front (i-1), itself (i) and the one behind (i+1), for its left then right
leg: sin(angle), cos(angle), velocity_scale * angular velocity (18 inputs; a
missing neighbour contributes zeros). The options add, in this order: sin
and cos of the segment's clock phase (``ControllerSpec.oscillator='clock'``)
and whether its own left and right feet touch the floor
(``foot_contact``). The two outputs, in [-1, 1], are the fractions of the
torque limit applied to its left and right hip.

With ``ControllerSpec.phase_input='relative'`` the oscillator inputs are
instead sin and cos of each leg's angle minus its phase (the left leg's
phase is the segment's, the right leg's half a cycle on): the leg's lead
on its oscillator, which a network can turn into a torque that makes the
leg follow its phase.

With ``phase_input='buehler'`` a leg's phase stands for the angle of a
Buehler clock (RHex's leg clock), whose stance share of the cycle and
stance arc are two more genes: the leg sweeps the arc about the foot-down
angle in that share of the cycle and turns the rest of the circle in the
rest.

With ``ControllerSpec.sides='antiphase'`` the network has one output, the
command of one leg, and drives each leg of the pair from that leg's own
side: the left leg from the inputs above, the right leg from the same
inputs with left and right swapped (in every neighbour's features and in the
contact input) and the oscillator phase half a cycle on (sin and cos
negated). The two legs are then one controller half a cycle apart, the
left-right antiphase of centipedes and of Aoi's and Ambe's models.

The clock of segment i has phase 2 pi (f t - lag i) at time t: segment i+1
does what segment i did lag cycles earlier, so a positive lag is a wave that
travels from head to tail (retrograde, as in centipedes) on any body length;
``ControllerSpec.wave='retrograde'`` keeps the lag positive.

The coupled oscillators (``oscillator='coupled'``) start from the clock's
phases and then run on their own (``advance_phases``): each turns at 2 pi f,
is pulled by Kuramoto coupling of strength K toward lag cycles behind the
segment in front and ahead of the one behind, and is reset by its feet's
contact, a pull of strength R toward phase 0 while the left foot is on the
floor and toward pi while the right one is (the continuous form of phase
resetting in Aoi's and Ambe's decentralised models). With K = R = 0 they
are the clock.

Every function here is pure and works for a body of any N. It computes with
``jax.numpy`` (traceable, jittable), or with NumPy when every array given is
a NumPy array: the C-MuJoCo reference and the benchmark's native loop run
the same controller without JAX.
"""

from __future__ import annotations

from types import ModuleType
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from centipede.config import ControllerSpec

N_NEIGHBOURS = 3  # the segment in front, itself, the one behind
N_SIDES = 2
N_LEG_FEATURES = 3  # sin, cos, scaled angular velocity
N_INPUTS = N_NEIGHBOURS * N_SIDES * N_LEG_FEATURES  # 18, the paper's
N_OUTPUTS = N_SIDES  # 2, one per leg; 1 with sides='antiphase'
N_CLOCK_INPUTS = 2  # sin, cos of the segment's clock phase
N_CONTACT_INPUTS = N_SIDES  # own left and right foot on the floor
N_CLOCK_GENES = 2  # frequency, lag
N_COUPLED_GENES = 4  # frequency, lag, coupling, reset
N_BUEHLER_GENES = 2  # stance share of the cycle, stance half-arc


def array_namespace(*arrays) -> ModuleType:
  """numpy if every array is a NumPy array or a number, else jax.numpy."""
  if all(isinstance(a, (np.ndarray, np.generic, int, float))
         for a in arrays):
    return np
  return jnp


def n_inputs(spec: ControllerSpec = ControllerSpec()) -> int:
  """Inputs of the segment network: 18, plus 2 for the oscillator (4 with
  phase_input 'relative' or 'buehler'), plus 2 for foot contact."""
  phase_inputs = 0
  if spec.oscillator != 'none':
    phase_inputs = N_CLOCK_INPUTS * (
        1 if spec.phase_input == 'absolute' else N_SIDES)
  return N_INPUTS + phase_inputs + N_CONTACT_INPUTS * spec.foot_contact


def n_outputs(spec: ControllerSpec = ControllerSpec()) -> int:
  """Outputs of the segment network: 2, one per leg (the paper), or 1, the
  one leg's command, with sides='antiphase'."""
  return 1 if spec.sides == 'antiphase' else N_OUTPUTS


class MLPParams(NamedTuple):
  """The network's weights: w1 (I, H), b1 (H,), w2 (H, O), b2 (O,), with
  O = n_outputs(spec)."""

  w1: jax.Array
  b1: jax.Array
  w2: jax.Array
  b2: jax.Array


def _sizes(spec: ControllerSpec) -> tuple[int, ...]:
  """Gene counts of W1, b1, W2, b2 and the clock genes."""
  h = spec.n_hidden
  oscillator = {'none': 0, 'clock': N_CLOCK_GENES,
                'coupled': N_COUPLED_GENES}[spec.oscillator]
  oscillator += N_BUEHLER_GENES * (spec.phase_input == 'buehler')
  outputs = n_outputs(spec)
  return (n_inputs(spec) * h, h, h * outputs, outputs, oscillator)


def genome_size(spec: ControllerSpec = ControllerSpec()) -> int:
  """Number of genes: 422 for the paper's 18-20-2 network; 464 with the
  clock (20 inputs and 2 clock genes), 504 with foot contact as well (22
  inputs); the coupled oscillators have 2 genes more than the clock;
  phase_input 'relative' has 2 H more (4 phase inputs), 'buehler' 2 H + 2
  (and the Buehler clock's genes); sides='antiphase' has H + 1 fewer (one
  output)."""
  return sum(_sizes(spec))


def _split(genome: jax.Array, spec: ControllerSpec) -> list[jax.Array]:
  sizes = _sizes(spec)
  if genome.shape != (sum(sizes),):
    raise ValueError(
        f'genome must have shape ({sum(sizes)},) for {spec.n_hidden} hidden '
        f'units, oscillator {spec.oscillator!r}, foot_contact '
        f'{spec.foot_contact}, sides {spec.sides!r} and phase_input '
        f'{spec.phase_input!r}, got {genome.shape}')
  edges = np.cumsum(sizes)[:-1].tolist()
  return array_namespace(genome).split(genome, edges)


def unpack(genome: jax.Array,
           spec: ControllerSpec = ControllerSpec()) -> MLPParams:
  """The network's weights from a genome f32[genome_size(spec)]."""
  w1, b1, w2, b2, _ = _split(genome, spec)
  h = spec.n_hidden
  return MLPParams(w1.reshape(n_inputs(spec), h), b1,
                   w2.reshape(h, n_outputs(spec)), b2)


def clock(genome: jax.Array,
          spec: ControllerSpec) -> tuple[jax.Array, jax.Array]:
  """(frequency in Hz, lag per segment in cycles) of the clock genes (g_f,
  g_lag), the first two oscillator genes: clock_max_hz * (1 + tanh(g_f)) / 2
  and 0.5 * tanh(g_lag), or 0.25 * (1 + tanh(g_lag)) with
  ``spec.wave='retrograde'``."""
  if spec.oscillator == 'none':
    raise ValueError(f'the oscillator is {spec.oscillator!r}: no clock genes')
  genes = _split(genome, spec)[-1]
  xp = array_namespace(genome)
  if spec.wave == 'retrograde':
    lag = 0.25 * (1 + xp.tanh(genes[1]))
  else:
    lag = 0.5 * xp.tanh(genes[1])
  return spec.clock_max_hz * (1 + xp.tanh(genes[0])) / 2, lag


def coupling(genome: jax.Array,
             spec: ControllerSpec) -> tuple[jax.Array, jax.Array]:
  """(coupling K, reset R), rad/s, of the coupled oscillators' last two
  genes (g_K, g_R): coupling_max * (1 + tanh(g_K)) / 2 and
  reset_max * (1 + tanh(g_R)) / 2."""
  if spec.oscillator != 'coupled':
    raise ValueError(f'the oscillator is {spec.oscillator!r}: no coupling '
                     'genes')
  genes = _split(genome, spec)[-1]
  xp = array_namespace(genome)
  return (spec.coupling_max * (1 + xp.tanh(genes[2])) / 2,
          spec.reset_max * (1 + xp.tanh(genes[3])) / 2)


def buehler(genome: jax.Array,
            spec: ControllerSpec) -> tuple[jax.Array, jax.Array]:
  """(stance share of the cycle, stance half-arc in rad) of the Buehler
  clock's genes (g_d, g_a), the last two: 0.5 + 0.45 * tanh(g_d), in
  (0.05, 0.95), and pi / 2 * (1 + tanh(g_a)), in (0, pi); both genes 0 give
  the uniform turn."""
  if spec.phase_input != 'buehler':
    raise ValueError(f'the phase input is {spec.phase_input!r}: no Buehler '
                     'clock genes')
  genes = _split(genome, spec)[-1]
  xp = array_namespace(genome)
  return (0.5 + 0.45 * xp.tanh(genes[-2]),
          np.pi / 2 * (1 + xp.tanh(genes[-1])))


def buehler_angle(phase, stance_share, half_arc):
  """The Buehler clock's leg angle, rad, at oscillator phases (any shape,
  rad): the leg sweeps from -half_arc to +half_arc (about the foot-down
  angle 0) in stance_share of the cycle, centred on phase 0, and turns the
  rest of the circle in the rest of the cycle. Continuous and increasing;
  stance_share = 0.5 with half_arc = pi / 2 is the phase itself (mod 2
  pi)."""
  xp = array_namespace(phase, stance_share, half_arc)
  cycle = xp.mod(phase / (2 * np.pi) + stance_share / 2, 1.0)
  stance = -half_arc + 2 * half_arc * cycle / stance_share
  swing = half_arc + (2 * np.pi - 2 * half_arc) * (
      (cycle - stance_share) / (1 - stance_share))
  return xp.where(cycle < stance_share, stance, swing)


def initial_phases(genome: jax.Array, spec: ControllerSpec,
                   n_segments: int):
  """(N,) the coupled oscillators' phases at the start, rad: the clock's,
  -2 pi lag i."""
  frequency, lag = clock(genome, spec)
  return clock_phases(frequency, lag, 0 * frequency, n_segments)


def advance_phases(phases, genome: jax.Array, contact, spec: ControllerSpec,
                   dt: float):
  """The coupled oscillators' phases (N,) one explicit Euler step of dt
  seconds later, with contact (N, 2) the feet on the floor:

    dphi_i/dt = 2 pi f + K [sin(phi_{i-1} - phi_i - 2 pi lag)
                            + sin(phi_{i+1} - phi_i + 2 pi lag)]
                - R (c_L,i - c_R,i) sin(phi_i)

  (a missing neighbour adds nothing). Phases are kept in (-pi, pi]."""
  xp = array_namespace(phases, genome)
  frequency, lag = clock(genome, spec)
  strength, reset = coupling(genome, spec)
  offset = 2 * np.pi * lag
  front = xp.sin(phases[:-1] - phases[1:] - offset)  # on segments 1..N-1
  behind = xp.sin(phases[1:] - phases[:-1] + offset)  # on segments 0..N-2
  pull = xp.pad(front, (1, 0)) + xp.pad(behind, (0, 1))
  contact = xp.asarray(contact, phases.dtype)
  push = (contact[:, 0] - contact[:, 1]) * xp.sin(phases)
  rate = 2 * np.pi * frequency + strength * pull - reset * push
  advanced = phases + dt * rate
  return xp.arctan2(xp.sin(advanced), xp.cos(advanced))


def clock_phases(frequency, lag, time, n_segments: int):
  """(N,) phase of each segment's clock at ``time`` s, rad:
  2 pi (frequency * time - lag * i)."""
  xp = array_namespace(frequency, lag, time)
  segment = xp.arange(n_segments)
  return 2 * np.pi * (frequency * time - lag * segment)


def observations(angles: jax.Array, velocities: jax.Array,
                 spec: ControllerSpec = ControllerSpec()) -> jax.Array:
  """Builds every segment's network input.

  Args:
    angles: (N, 2) hip angles of the left and right leg of each segment, rad.
    velocities: (N, 2) their angular velocities, rad/s.
    spec: the controller setting (for velocity_scale).

  Returns:
    (N, 18) inputs: row i holds segments i-1, i, i+1 (zeros where missing),
    each as [sin L, cos L, w L, sin R, cos R, w R].
  """
  xp = array_namespace(angles, velocities)
  features = xp.stack(
      [xp.sin(angles), xp.cos(angles), spec.velocity_scale * velocities],
      axis=-1,
  ).reshape(angles.shape[0], N_SIDES * N_LEG_FEATURES)
  padded = xp.pad(features, ((1, 1), (0, 0)))
  n = angles.shape[0]
  return xp.concatenate([padded[:n], padded[1:n + 1], padded[2:]], axis=-1)


def mlp(params: MLPParams, inputs: jax.Array) -> jax.Array:
  """tanh(tanh(inputs @ w1 + b1) @ w2 + b2): (..., I) -> (..., O)."""
  xp = array_namespace(inputs, *params)
  hidden = xp.tanh(inputs @ params.w1 + params.b1)
  return xp.tanh(hidden @ params.w2 + params.b2)


def leg_commands(genome: jax.Array, angles: jax.Array, velocities: jax.Array,
                 spec: ControllerSpec = ControllerSpec(), time=0.0,
                 contact=None, phases=None) -> jax.Array:
  """The whole body's commands, (N, 2) in [-1, 1], from one genome.

  Args:
    genome: f32[genome_size(spec)].
    angles: (N, 2) hip angles, rad.
    velocities: (N, 2) hip angular velocities, rad/s.
    spec: the controller setting.
    time: seconds since the trial's start (read by the clock only).
    contact: (N, 2) bool, whether each foot touches the floor; needed
      with spec.foot_contact, ignored otherwise.
    phases: (N,) the coupled oscillators' phases (``initial_phases``, then
      ``advance_phases``); needed with oscillator 'coupled', ignored
      otherwise.
  """
  xp = array_namespace(genome, angles, velocities)
  phase = _segment_phases(genome, spec, time, angles.shape[0], phases)
  if spec.foot_contact:
    if contact is None:
      raise ValueError('foot_contact is on: leg_commands needs contact')
    contact = xp.asarray(contact)
  params = unpack(genome, spec)
  if spec.sides != 'antiphase':
    return mlp(params,
               _inputs(genome, angles, velocities, spec, phase, contact))
  right = _inputs(genome, angles[:, ::-1], velocities[:, ::-1], spec,
                  None if phase is None else phase + np.pi,
                  None if contact is None else contact[:, ::-1])
  left = _inputs(genome, angles, velocities, spec, phase, contact)
  return xp.concatenate([mlp(params, left), mlp(params, right)], axis=-1)


def _segment_phases(genome, spec: ControllerSpec, time, n_segments: int,
                    phases):
  """(N,) each segment's oscillator phase, rad, or None without one."""
  if spec.oscillator == 'clock':
    frequency, lag = clock(genome, spec)
    return clock_phases(frequency, lag, time, n_segments)
  if spec.oscillator == 'coupled':
    if phases is None:
      raise ValueError('the oscillators are coupled: leg_commands needs '
                       'phases')
    return phases
  return None


def leg_references(genome: jax.Array, phase, spec: ControllerSpec):
  """(N, 2) the angle that each leg's phase stands for, rad, from the
  segments' oscillator phases (N,): the left leg's phase is the segment's,
  the right leg's half a cycle on; the phases themselves, or with
  spec.phase_input='buehler' their ``buehler_angle``."""
  xp = array_namespace(genome, phase)
  both = xp.stack([phase, phase + np.pi], axis=-1)
  if spec.phase_input == 'buehler':
    return buehler_angle(both, *buehler(genome, spec))
  return both


def _inputs(genome, angles, velocities, spec: ControllerSpec, phase,
            contact):
  """(N, n_inputs(spec)) the network's inputs: the observations, then sin
  and cos of the phase (N,) if not None (with spec.phase_input 'relative'
  or 'buehler', sin and cos of each leg's angle minus its
  ``leg_references``), then the contact (N, 2) if spec.foot_contact."""
  inputs = observations(angles, velocities, spec)
  xp = array_namespace(inputs)
  extra = []
  if phase is not None and spec.phase_input != 'absolute':
    offset = angles - leg_references(genome, phase, spec)
    extra.append(xp.stack([xp.sin(offset), xp.cos(offset)], axis=-1)
                 .reshape(angles.shape[0], N_SIDES * N_CLOCK_INPUTS))
  elif phase is not None:
    extra += [xp.sin(phase)[:, None], xp.cos(phase)[:, None]]
  if spec.foot_contact:
    extra.append(contact)
  if not extra:
    return inputs
  return xp.concatenate([inputs, *[xp.asarray(e).astype(inputs.dtype)
                                   for e in extra]], axis=-1)
