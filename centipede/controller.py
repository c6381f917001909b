"""The segment controller: one tanh MLP shared by every segment
(docs/spec.md §2), with its options as small tables of pure functions.

    state = controller.init(genome, spec, n_segments)
    commands, state = controller.step(genome, spec, state, observation)

``commands`` (N, 2) in [-1, 1] are the fractions of the torque limit applied
to each segment's left and right hip. Segment i's network sees, for the
segment in front (i-1), itself (i) and the one behind (i+1), for its left
then right leg: sin(angle), cos(angle), velocity_scale * angular velocity
(the paper's 18 inputs; a missing neighbour contributes zeros), then the
inputs that the options add: the phase input's, then the foot contact's.
A body with H hinges per leg (stepping legs: H = 2, the hips then the lift
hinges) gives the network these three features of each of a segment's
2 H hinges, 18 H inputs in all, and takes 2 H commands a segment, in the
order of the hinges (``body.CompiledBody.joint_qpos``); ``hinges`` below is
H, and the observation's last axis is 2 H.

Each option family of ``ControllerSpec`` is a table here, one entry per
option, each entry a few pure functions chosen once from the spec:

  oscillator   OSCILLATORS   its genes, its initial State, the segments'
                             phases at a step and the State after it
  wave         WAVES         the lag per segment from the lag gene
  phase_input  PHASE_INPUTS  its genes and the inputs made of the phases
  foot_contact FOOT_CONTACT  the inputs made of the feet's floor contact
  sides        SIDES         the outputs and how they drive the two legs
  law          LAWS          its genes, whether the genome holds the
                             network, and what turns the observation into
                             commands: the network, a fixed law tracking
                             the phases, or the designed gait's PD law

The genome is one flat float32 vector laid out by ``layout(spec)``: the
network's W1 (I x H, row-major), b1 (H), W2 (H x O, row-major), b2 (O)
(unless the law has no network), then the genes of the oscillator, of the
phase input and of the law, named by their tables.

Adding an option is adding one entry to its table (and its name to the
option's tuple in config.py, which validates specs without importing this
module; ``_check_tables`` fails on import if the two disagree).

Every function is pure, works for a body of any N, and computes with
``jax.numpy`` (traceable, jittable) or, when every array given is a NumPy
array, with NumPy: the C-MuJoCo engines run the same controller without JAX.
Genomes and observations may carry leading batch axes (..., G) and
(..., N, 2): the native engine computes a whole population in one call.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Callable
from types import ModuleType
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from centipede import config
from centipede.config import ControllerSpec

N_NEIGHBOURS = 3  # the segment in front, itself, the one behind
N_SIDES = 2
N_LEG_FEATURES = 3  # sin, cos, scaled angular velocity
N_INPUTS = N_NEIGHBOURS * N_SIDES * N_LEG_FEATURES  # 18, the paper's

Genes = dict[str, Any]  # a genome split by ``layout``: name -> (..., size)


_HOST_ARRAYS = (np.ndarray, np.generic, int, float)


def array_namespace(*arrays) -> ModuleType:
  """numpy if every array is a NumPy array or a number, else jax.numpy."""
  for a in arrays:  # a loop, not all(): this runs several times a step
    if not isinstance(a, _HOST_ARRAYS):
      return jnp
  return np


class Observation(NamedTuple):
  """What the controller reads of the body at a control step.

  Attributes:
    angles: (..., N, 2 H) hinge angles of each segment's left and right leg,
      rad: the hips (L, R), then with stepping legs the lift hinges (L, R).
    velocities: (..., N, 2 H) their angular velocities, rad/s.
    contact: (..., N, 2) bool, whether each foot touched the floor after the
      previous step (read by foot_contact and the coupled oscillators).
    time: seconds since the trial's start (read by the clock).
    dt: seconds since the previous control step (the coupled oscillators'
      Euler step).
  """

  angles: Any
  velocities: Any
  contact: Any
  time: Any
  dt: float


class State(NamedTuple):
  """The controller's running state between control steps.

  Attributes:
    phases: (..., N) the coupled oscillators' phases at the last control
      step, rad, or (..., N, 2) the per-leg oscillators' (left, right);
      (..., 0) for the other oscillators, which have no state.
  """

  phases: Any


class MLPParams(NamedTuple):
  """The network's weights: w1 (..., I, H), b1 (..., H), w2 (..., H, O),
  b2 (..., O), with I = n_inputs(spec) and O = n_outputs(spec)."""

  w1: jax.Array
  b1: jax.Array
  w2: jax.Array
  b2: jax.Array


# --- oscillator: none, clock, coupled --------------------------------------

@dataclasses.dataclass(frozen=True)
class Oscillator:
  """One oscillator option.

  Attributes:
    genes: the names of its genes, in genome order (one gene each).
    phase_inputs: whether the network may see a phase (then the phase input
      adds its inputs).
    initial: (genes, spec, n_segments) -> State.phases at the start.
    phases: (genes, spec, state, observation) -> (phase (..., N), or
      (..., N, 2) with per_leg, or None; State.phases after this step).
    per_leg: whether each leg has a phase of its own (the network then sees
      both of its segment's).
  """

  genes: tuple[str, ...]
  phase_inputs: bool
  initial: Callable[..., Any]
  phases: Callable[..., tuple[Any, Any]]
  per_leg: bool = False


def _no_phases(genes: Genes, spec: ControllerSpec, n_segments: int):
  return _xp(genes).zeros((*_lead(genes), 0), np.float32)


def _clock_now(genes: Genes, spec: ControllerSpec, state: State,
               observation: Observation):
  frequency, lag = clock_parameters(genes, spec)
  n_segments = observation.angles.shape[-2]
  return (clock_phases(frequency, lag, observation.time, n_segments),
          state.phases)


def _coupled_initial(genes: Genes, spec: ControllerSpec, n_segments: int):
  frequency, lag = clock_parameters(genes, spec)
  return clock_phases(frequency, lag, 0 * _per_segment(frequency), n_segments)


def _coupled_now(genes: Genes, spec: ControllerSpec, state: State,
                 observation: Observation):
  # The phases move on over the interval that ended at this step, pulled by
  # the contact seen at its end; at the first step there is no interval.
  xp = array_namespace(state.phases, observation.contact)
  advanced = advance_phases(genes, spec, state.phases, observation.contact,
                            observation.dt)
  phases = xp.where(observation.time > 0, advanced, state.phases)
  return phases, phases


def _per_leg_initial(genes: Genes, spec: ControllerSpec, n_segments: int):
  # Every phase starts at 0: no lag from segment to segment, no offset
  # between the sides; whatever order the legs find is their own.
  return _xp(genes).zeros((*_lead(genes), n_segments, N_SIDES), np.float32)


def _per_leg_now(genes: Genes, spec: ControllerSpec, state: State,
                 observation: Observation):
  xp = array_namespace(state.phases, observation.contact)
  advanced = advance_leg_phases(genes, spec, state.phases,
                                observation.contact, observation.dt)
  phases = xp.where(observation.time > 0, advanced, state.phases)
  return phases, phases


OSCILLATORS: dict[str, Oscillator] = {
    'none': Oscillator((), False, _no_phases,
                       lambda genes, spec, state, obs: (None, state.phases)),
    'clock': Oscillator(('frequency', 'lag'), True, _no_phases, _clock_now),
    'coupled': Oscillator(('frequency', 'lag', 'coupling', 'reset'), True,
                          _coupled_initial, _coupled_now),
    'per_leg': Oscillator(('frequency', 'feedback'), True, _per_leg_initial,
                          _per_leg_now, per_leg=True),
}


# --- wave: the lag per segment from its gene -------------------------------

WAVES: dict[str, Callable[[Any, ModuleType], Any]] = {
    'free': lambda gene, xp: 0.5 * xp.tanh(gene),  # (-0.5, 0.5) cycles
    'retrograde': lambda gene, xp: 0.25 * (1 + xp.tanh(gene)),  # (0, 0.5)
}


# --- phase input: absolute, relative, buehler ------------------------------

@dataclasses.dataclass(frozen=True)
class PhaseInput:
  """One phase-input option.

  Attributes:
    genes: the names of its genes, in genome order.
    n_inputs: the inputs it adds when there is a phase.
    references: (genes, spec, phase (..., N)) -> (..., N, 2) the angle each
      leg's phase stands for, rad, or None if its inputs are the phase's own.
  """

  genes: tuple[str, ...]
  n_inputs: int
  references: Callable[..., Any]


def _leg_phases(phase):
  """(..., N, 2): the left leg's phase is the segment's, the right leg's
  half a cycle on."""
  xp = array_namespace(phase)
  return xp.stack([phase, phase + np.pi], axis=-1)


def _buehler_references(genes: Genes, spec: ControllerSpec, phase):
  stance_share, half_arc = buehler_parameters(genes)
  return buehler_angle(_leg_phases(phase), stance_share[..., None, None],
                       half_arc[..., None, None])


PHASE_INPUTS: dict[str, PhaseInput] = {
    'absolute': PhaseInput((), 2, lambda genes, spec, phase: None),
    'relative': PhaseInput((), 4,
                           lambda genes, spec, phase: _leg_phases(phase)),
    'buehler': PhaseInput(('stance_share', 'half_arc'), 4,
                          _buehler_references),
}


# --- foot contact: off, on -------------------------------------------------

FOOT_CONTACT: dict[bool, int] = {False: 0, True: N_SIDES}  # inputs added


# --- sides: independent, antiphase -----------------------------------------

@dataclasses.dataclass(frozen=True)
class Sides:
  """One sides option.

  Attributes:
    n_outputs: the network's outputs.
    commands: (network, inputs, observation, phase) -> (..., N, 2), where
      network maps inputs (..., N, I) to outputs (..., N, n_outputs) and
      inputs(angles, velocities, phase, contact) builds them.
  """

  n_outputs: int
  commands: Callable[..., Any]


def _antiphase_commands(network, inputs, observation: Observation, phase):
  """The right leg's command is the left leg's network seen from the right:
  left and right swapped in every input, its phase half a cycle on."""
  xp = array_namespace(observation.angles, observation.velocities)
  swap = lambda pair: pair[..., ::-1]  # noqa: E731
  right = inputs(swap(observation.angles), swap(observation.velocities),
                 phase + np.pi, swap(observation.contact))
  left = inputs(observation.angles, observation.velocities, phase,
                observation.contact)
  return xp.concatenate([network(left), network(right)], axis=-1)


SIDES: dict[str, Sides] = {
    'independent': Sides(N_SIDES, lambda network, inputs, obs, phase: network(
        inputs(obs.angles, obs.velocities, phase, obs.contact))),
    'antiphase': Sides(1, _antiphase_commands),
}


# --- law: network, tracking, designed --------------------------------------

# The tracking law's saturation: the torque reaches 0.995 of its limit when
# k sin(lead) saturates its own tanh.
TRACKING_SATURATION = 3.0
# The designed law's stance share of the cycle: 0.5 + DUTY_SPAN tanh(g).
DESIGNED_DUTY_SPAN = 0.4


@dataclasses.dataclass(frozen=True)
class Law:
  """One law option.

  Attributes:
    genes: the names of its genes, in genome order after the oscillator's
      and the phase input's.
    network: whether the genome holds the network's weights (the designed
      law has none; the tracking law keeps them, ignored, so that an
      evolved genome replays under it).
    commands: (genes, spec, observation, phase (..., N) or None) ->
      commands (..., N, 2 H).
  """

  genes: tuple[str, ...]
  network: bool
  commands: Callable[..., Any]


def _network_commands(genes: Genes, spec: ControllerSpec,
                      observation: Observation, phase):
  params = _network(genes, spec, observation.angles.shape[-1] // N_SIDES)
  return SIDES[spec.sides].commands(
      lambda inputs: mlp(params, inputs), _input_builder(genes, spec),
      observation, phase)


def _tracking_commands(genes: Genes, spec: ControllerSpec,
                       observation: Observation, phase):
  """-tanh(3 tanh(k sin(theta - reference))) for each leg, the reference
  the angle its phase stands for (``leg_references``): a torque that turns
  a leg back toward its reference, two weights of the network's shape (a
  hidden unit of gain k on sin of the lead, an output weight of -3)."""
  xp = array_namespace(observation.angles, phase)
  references = PHASE_INPUTS[spec.phase_input].references(genes, spec, phase)
  lead = observation.angles - (_leg_phases(phase) if references is None
                               else references)
  return -xp.tanh(TRACKING_SATURATION
                  * xp.tanh(spec.tracking_gain * xp.sin(lead)))


def _designed_commands(genes: Genes, spec: ControllerSpec,
                       observation: Observation, phase):
  """The PD law toward ``designed_targets``: kp (target - angle) - kd
  angular velocity for every hinge, clipped to [-1, 1] (the torque
  limits)."""
  xp = array_namespace(observation.angles, observation.velocities, phase)
  hips, lifts = designed_targets(genes, spec, phase)
  targets = xp.concatenate([hips, lifts], axis=-1)
  torque = (spec.designed_kp * (targets - observation.angles)
            - spec.designed_kd * observation.velocities)
  return xp.clip(torque, -1.0, 1.0)


LAWS: dict[str, Law] = {
    'network': Law((), True, _network_commands),
    'tracking': Law((), True, _tracking_commands),
    'designed': Law(('duty', 'left_right', 'sweep', 'lift', 'press'), False,
                    _designed_commands),
}


def _check_tables() -> None:
  """Each table names exactly the options that config.py accepts."""
  for table, names in ((OSCILLATORS, config.OSCILLATORS),
                       (WAVES, config.WAVES), (SIDES, config.SIDES),
                       (PHASE_INPUTS, config.PHASE_INPUTS),
                       (LAWS, config.LAWS)):
    if tuple(table) != names:
      raise ImportError(f'controller options {tuple(table)} differ from '
                        f"config's {names}")
  phased = tuple(name for name, oscillator in OSCILLATORS.items()
                 if oscillator.initial is not _no_phases)
  if phased != config.PHASED_OSCILLATORS:
    raise ImportError(f'the oscillators with phases {phased} differ from '
                      f"config's {config.PHASED_OSCILLATORS}")


_check_tables()


# --- the gene layout, derived from the tables ------------------------------

_NETWORK = ('w1', 'b1', 'w2', 'b2')


def _check_hinges(hinges: int) -> None:
  if not isinstance(hinges, int) or isinstance(hinges, bool) or hinges < 1:
    raise ValueError(f'hinges (per leg) must be an integer >= 1, got '
                     f'{hinges!r}')


def n_outputs(spec: ControllerSpec = ControllerSpec(), hinges: int = 1
              ) -> int:
  """Outputs of the segment network: 2 H, one per leg and hinge (the
  paper's 2), or H with sides='antiphase'."""
  _check_hinges(hinges)
  return SIDES[spec.sides].n_outputs * hinges


def n_inputs(spec: ControllerSpec = ControllerSpec(), hinges: int = 1) -> int:
  """Inputs of the segment network: the paper's 18 per hinge of a leg (6
  with neighbours False: its own segment's) plus what the options add
  (``PHASE_INPUTS``' n_inputs when there is an oscillator,
  ``FOOT_CONTACT``'s)."""
  _check_hinges(hinges)
  oscillator = OSCILLATORS[spec.oscillator]
  phase = (PHASE_INPUTS[spec.phase_input].n_inputs
           * (N_SIDES if oscillator.per_leg else 1)
           if oscillator.phase_inputs else 0)
  seen = N_NEIGHBOURS if spec.neighbours else 1
  return (seen * N_SIDES * N_LEG_FEATURES * hinges + phase
          + FOOT_CONTACT[spec.foot_contact])


@functools.lru_cache(maxsize=64)  # read at every control step
def layout(spec: ControllerSpec = ControllerSpec(), hinges: int = 1
           ) -> tuple[tuple[str, int], ...]:
  """The genome's blocks in order, (name, gene count): w1, b1, w2, b2 (if
  the law has a network), then one gene per name of the oscillator's, the
  phase input's and the law's ``genes``; hinges is the body's per leg
  (BodySpec.leg_hinges)."""
  h, outputs = spec.n_hidden, n_outputs(spec, hinges)
  network = (tuple(zip(_NETWORK, (n_inputs(spec, hinges) * h, h,
                                  h * outputs, outputs), strict=True))
             if LAWS[spec.law].network else ())
  names = (OSCILLATORS[spec.oscillator].genes
           + PHASE_INPUTS[spec.phase_input].genes + LAWS[spec.law].genes)
  return network + tuple((name, 1) for name in names)


def gene_index(spec: ControllerSpec, name: str, hinges: int = 1) -> int:
  """Where the single gene ``name`` of ``layout(spec, hinges)`` sits in the
  genome; ValueError if the spec has no such gene."""
  start = 0
  for block, size in layout(spec, hinges):
    if block == name and name not in _NETWORK:
      return start
    start += size
  raise ValueError(f'{spec} has no gene {name!r}')


def genome_size(spec: ControllerSpec = ControllerSpec(), hinges: int = 1
                ) -> int:
  """Number of genes, the sum of ``layout(spec, hinges)``: 422 for the
  paper's 18-20-2 network, 824 for its 36-20-4 on stepping legs."""
  return sum(size for _, size in layout(spec, hinges))


def split_genes(genome, spec: ControllerSpec, hinges: int = 1) -> Genes:
  """genome (..., genome_size(spec, hinges)) split by ``layout``: the
  network's blocks (..., size) and each single gene (...,); ValueError
  naming the options if the length is wrong."""
  size, slices = _gene_slices(spec, hinges)
  if genome.shape[-1:] != (size,):
    raise ValueError(
        f'genome must have shape ({size},) for {spec.n_hidden} hidden '
        f'units, {hinges} hinge(s) a leg, oscillator {spec.oscillator!r}, '
        f'foot_contact {spec.foot_contact}, sides {spec.sides!r} and '
        f'phase_input {spec.phase_input!r}, got {genome.shape}')
  return {name: genome[..., index] for name, index in slices}


@functools.lru_cache(maxsize=64)  # read at every control step
def _gene_slices(spec: ControllerSpec, hinges: int):
  """(genome_size, ((name, index), ...)): where ``split_genes`` takes each
  block of ``layout(spec, hinges)`` from, a slice for the network's blocks
  and an integer for the single genes."""
  slices, start = [], 0
  for name, n in layout(spec, hinges):
    slices.append((name, slice(start, start + n) if name in _NETWORK
                   else start))
    start += n
  return start, tuple(slices)


def _xp(genes: Genes) -> ModuleType:
  return array_namespace(next(iter(genes.values())))


def _lead(genes: Genes) -> tuple[int, ...]:
  """The genome's leading (batch) axes: a network block's less its last,
  or a single gene's (a designed genome has no network)."""
  if 'b2' in genes:
    return genes['b2'].shape[:-1]
  return next(iter(genes.values())).shape


def unpack(genome, spec: ControllerSpec = ControllerSpec(), hinges: int = 1
           ) -> MLPParams:
  """The network's weights from a genome (..., genome_size(spec, hinges))."""
  return _network(split_genes(genome, spec, hinges), spec, hinges)


def zero_network(genome, spec: ControllerSpec, hinges: int = 1):
  """A copy of genome (..., genome_size(spec, hinges)) with every weight and
  bias of the network 0 and the oscillator's and phase input's genes kept:
  a network that commands nothing."""
  xp = array_namespace(genome)
  size = sum(n for name, n in layout(spec, hinges) if name in _NETWORK)
  split_genes(genome, spec, hinges)  # checks the length
  mask = xp.arange(genome.shape[-1]) >= size
  return xp.where(mask, genome, xp.zeros_like(genome))


def _network(genes: Genes, spec: ControllerSpec, hinges: int) -> MLPParams:
  lead, h = _lead(genes), spec.n_hidden
  return MLPParams(
      genes['w1'].reshape(*lead, n_inputs(spec, hinges), h), genes['b1'],
      genes['w2'].reshape(*lead, h, n_outputs(spec, hinges)), genes['b2'])


def clock_parameters(genes: Genes, spec: ControllerSpec):
  """(frequency in Hz, lag per segment in cycles), each (...,), of the genes
  'frequency' (g_f) and 'lag' (g_lag): clock_max_hz * (1 + tanh(g_f)) / 2
  and the lag of ``WAVES[spec.wave]``."""
  xp = _xp(genes)
  return (spec.clock_max_hz * (1 + xp.tanh(genes['frequency'])) / 2,
          WAVES[spec.wave](genes['lag'], xp))


def coupling_parameters(genes: Genes, spec: ControllerSpec):
  """(coupling K, reset R), rad/s, of the genes 'coupling' (g_K) and
  'reset' (g_R): coupling_max * (1 + tanh(g_K)) / 2 and
  reset_max * (1 + tanh(g_R)) / 2."""
  xp = _xp(genes)
  return (spec.coupling_max * (1 + xp.tanh(genes['coupling'])) / 2,
          spec.reset_max * (1 + xp.tanh(genes['reset'])) / 2)


def feedback_parameters(genes: Genes, spec: ControllerSpec):
  """(frequency in Hz, feedback gain sigma in rad/s), each (...,), of the
  per-leg oscillators' genes 'frequency' (g_f) and 'feedback' (g_s):
  clock_max_hz * (1 + tanh(g_f)) / 2 and feedback_max * (1 + tanh(g_s)) / 2,
  sigma >= 0."""
  xp = _xp(genes)
  return (spec.clock_max_hz * (1 + xp.tanh(genes['frequency'])) / 2,
          spec.feedback_max * (1 + xp.tanh(genes['feedback'])) / 2)


def buehler_parameters(genes: Genes):
  """(stance share of the cycle, stance half-arc in rad) of the genes
  'stance_share' (g_d) and 'half_arc' (g_a): 0.5 + 0.45 * tanh(g_d), in
  (0.05, 0.95), and pi / 2 * (1 + tanh(g_a)), in (0, pi); both genes 0 give
  the uniform turn."""
  xp = _xp(genes)
  return (0.5 + 0.45 * xp.tanh(genes['stance_share']),
          np.pi / 2 * (1 + xp.tanh(genes['half_arc'])))


def designed_parameters(genes: Genes, spec: ControllerSpec):
  """(stance duty, left-right phase in cycles, hip sweep, swing lift and
  stance press in rad), each (...,), of the designed law's genes 'duty',
  'left_right', 'sweep', 'lift' and 'press': 0.5 + 0.4 tanh(g) in
  (0.1, 0.9); (1 + tanh(g)) / 2 in (0, 1), the right leg that share of a
  cycle after the left (0.5 at g = 0: antiphase); and max (1 + tanh(g)) / 2
  with max spec.designed_sweep_max_deg, designed_lift_max_deg and
  designed_press_max_deg."""
  xp = _xp(genes)
  half = lambda gene: (1 + xp.tanh(genes[gene])) / 2  # noqa: E731
  return (0.5 + DESIGNED_DUTY_SPAN * xp.tanh(genes['duty']),
          half('left_right'),
          np.radians(spec.designed_sweep_max_deg) * half('sweep'),
          np.radians(spec.designed_lift_max_deg) * half('lift'),
          np.radians(spec.designed_press_max_deg) * half('press'))


def designed_targets(genes: Genes, spec: ControllerSpec, phase):
  """(hip targets, lift targets), rad, each (..., N, 2) for the left and
  right leg, at the segments' clock phases (..., N).

  The left leg's cycle is its segment's phase, the right leg's left_right
  of a cycle later. In the first share duty of its cycle a leg stands: the
  hip sweeps at constant speed from -sweep (forward) to +sweep (backward)
  with its foot pressed down (lift -press); in the rest it swings back to
  -sweep at constant speed with its foot raised along a half sine of
  height lift."""
  xp = array_namespace(phase, genes['duty'])
  duty, left_right, sweep, lift, press = (
      value[..., None, None] for value in designed_parameters(genes, spec))
  legs = xp.stack([phase, phase - 2 * np.pi * left_right[..., 0]], axis=-1)
  cycle = xp.mod(legs / (2 * np.pi), 1.0)
  standing = cycle < duty
  stance = xp.clip(cycle / duty, 0.0, 1.0)
  swing = xp.clip((cycle - duty) / (1 - duty), 0.0, 1.0)
  hips = xp.where(standing, sweep * (2 * stance - 1),
                  sweep * (1 - 2 * swing))
  lifts = xp.where(standing, -press, lift * xp.sin(np.pi * swing))
  return hips, lifts


def designed(genome, spec: ControllerSpec, hinges: int = 2):
  """``designed_parameters`` of a genome; ValueError if its law is not
  'designed'."""
  if spec.law != 'designed':
    raise ValueError(f"the law is {spec.law!r}: no designed genes")
  return designed_parameters(split_genes(genome, spec, hinges), spec)


def clock(genome, spec: ControllerSpec, hinges: int = 1):
  """``clock_parameters`` of a genome; ValueError without an oscillator."""
  if 'frequency' not in OSCILLATORS[spec.oscillator].genes:
    raise ValueError(f'the oscillator is {spec.oscillator!r}: no clock genes')
  return clock_parameters(split_genes(genome, spec, hinges), spec)


def coupling(genome, spec: ControllerSpec, hinges: int = 1):
  """``coupling_parameters`` of a genome; ValueError if its oscillator has
  no coupling genes."""
  if 'coupling' not in OSCILLATORS[spec.oscillator].genes:
    raise ValueError(f'the oscillator is {spec.oscillator!r}: no coupling '
                     'genes')
  return coupling_parameters(split_genes(genome, spec, hinges), spec)


def feedback(genome, spec: ControllerSpec, hinges: int = 1):
  """``feedback_parameters`` of a genome; ValueError if its oscillator is
  not 'per_leg'."""
  if 'feedback' not in OSCILLATORS[spec.oscillator].genes:
    raise ValueError(f'the oscillator is {spec.oscillator!r}: no feedback '
                     'gene')
  return feedback_parameters(split_genes(genome, spec, hinges), spec)


def buehler(genome, spec: ControllerSpec):
  """``buehler_parameters`` of a genome; ValueError if its phase input has
  no Buehler clock genes."""
  if 'stance_share' not in PHASE_INPUTS[spec.phase_input].genes:
    raise ValueError(f'the phase input is {spec.phase_input!r}: no Buehler '
                     'clock genes')
  return buehler_parameters(split_genes(genome, spec))


# --- the dynamics ----------------------------------------------------------

def clock_phases(frequency, lag, time, n_segments: int):
  """(..., N) phase of each segment's clock at ``time`` s, rad:
  2 pi (frequency * time - lag * i), for frequency and lag of shape (...,).
  Segment i+1 does what segment i did lag cycles earlier, so a positive lag
  is a wave from head to tail (retrograde, as in centipedes)."""
  xp = array_namespace(frequency, lag, time)
  segment = xp.arange(n_segments)
  return 2 * np.pi * (_per_segment(frequency) * time
                      - _per_segment(lag) * segment)


def _zero_pad(x, before: int, after: int, axis: int):
  """x (NumPy or JAX) with before zeros ahead of it and after zeros behind
  it along axis. (NumPy's pad spends more on its Python than the engine c's
  physics step of a segment; a filled array holds the same numbers.)"""
  xp = array_namespace(x)
  axis %= x.ndim
  if xp is not np:
    widths = [(0, 0)] * x.ndim
    widths[axis] = (before, after)
    return xp.pad(x, widths)
  shape = list(x.shape)
  shape[axis] += before + after
  padded = np.zeros(shape, x.dtype)
  padded[(slice(None),) * axis + (slice(before, before + x.shape[axis]),)] = x
  return padded


def _per_segment(value):
  """value (...,) as (..., 1), to broadcast over segments."""
  return value[..., None]


def advance_phases(genes: Genes, spec: ControllerSpec, phases, contact,
                   dt: float):
  """The coupled oscillators' phases (..., N) one explicit Euler step of dt
  seconds later, with contact (..., N, 2) the feet on the floor:

    dphi_i/dt = 2 pi f + K [sin(phi_{i-1} - phi_i - 2 pi lag)
                            + sin(phi_{i+1} - phi_i + 2 pi lag)]
                - R (c_L,i - c_R,i) sin(phi_i)

  (a missing neighbour adds nothing): Kuramoto coupling toward lag cycles
  behind the segment in front, and the continuous form of the phase reset
  of Aoi's and Ambe's models. Phases are kept in (-pi, pi]."""
  xp = array_namespace(phases, contact)
  frequency, lag = clock_parameters(genes, spec)
  strength, reset = coupling_parameters(genes, spec)
  frequency, lag, strength, reset = map(_per_segment,
                                        (frequency, lag, strength, reset))
  offset = 2 * np.pi * lag
  front = xp.sin(phases[..., :-1] - phases[..., 1:] - offset)  # seg 1..N-1
  behind = xp.sin(phases[..., 1:] - phases[..., :-1] + offset)  # 0..N-2
  pull = _zero_pad(front, 1, 0, axis=-1) + _zero_pad(behind, 0, 1, axis=-1)
  contact = xp.asarray(contact, phases.dtype)
  push = (contact[..., 0] - contact[..., 1]) * xp.sin(phases)
  rate = 2 * np.pi * frequency + strength * pull - reset * push
  advanced = phases + dt * rate
  return xp.arctan2(xp.sin(advanced), xp.cos(advanced))


def advance_leg_phases(genes: Genes, spec: ControllerSpec, phases, contact,
                       dt: float):
  """The per-leg oscillators' phases (..., N, 2) one explicit Euler step of
  dt seconds later, with contact (..., N, 2) each foot on the floor:

    dphi_l/dt = 2 pi f - sigma N_l cos(phi_l)

  for every leg l, N_l its own foot's load. The load is the foot's contact,
  1 while it touches the floor and 0 while it is in the air (a proxy for
  the normal force that every engine reads alike): the term holds a
  loaded leg's phase near 3 pi / 2 (Owaki et al. 2013's local load
  feedback) and nothing couples one leg's phase to another's. Phases are
  kept in (-pi, pi]."""
  xp = array_namespace(phases, contact)
  frequency, sigma = feedback_parameters(genes, spec)
  frequency, sigma = frequency[..., None, None], sigma[..., None, None]
  load = xp.asarray(contact, phases.dtype)
  rate = 2 * np.pi * frequency - sigma * load * xp.cos(phases)
  advanced = phases + dt * rate
  return xp.arctan2(xp.sin(advanced), xp.cos(advanced))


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


def leg_references(genome, phase, spec: ControllerSpec):
  """(..., N, 2) the angle each leg's phase stands for, rad, from the
  segments' phases (..., N): the left leg's phase is the segment's, the
  right leg's half a cycle on; with phase_input 'buehler', their
  ``buehler_angle``."""
  genes = split_genes(genome, spec)
  references = PHASE_INPUTS[spec.phase_input].references(genes, spec, phase)
  return _leg_phases(phase) if references is None else references


def observations(angles, velocities,
                 spec: ControllerSpec = ControllerSpec()):
  """The paper's network inputs.

  Args:
    angles: (..., N, 2 H) hinge angles of the left and right leg, rad
      (H = 1: the hips).
    velocities: (..., N, 2 H) their angular velocities, rad/s.
    spec: the controller setting (for velocity_scale).

  Returns:
    (..., N, 18 H) inputs: row i holds segments i-1, i, i+1 (zeros where
    missing), each as [sin L, cos L, w L, sin R, cos R, w R] of each of its
    hinges in turn; with spec.neighbours False (..., N, 6 H), segment i's
    own alone; with spec.frozen_neighbours the neighbours' as if at rest
    (angle 0, speed 0: [0, 1, 0] for each hinge), whatever they do.
  """
  xp = array_namespace(angles, velocities)
  *lead, n, n_hinges = angles.shape
  width = n_hinges * N_LEG_FEATURES
  if not spec.neighbours:
    return xp.stack([xp.sin(angles), xp.cos(angles),
                     spec.velocity_scale * velocities],
                    axis=-1).reshape(*lead, n, width)
  if xp is np:  # the same numbers, written in place: fewer NumPy calls
    padded = np.zeros((*lead, n + 2, n_hinges, N_LEG_FEATURES),
                      np.result_type(angles, velocities, np.float32))
    np.sin(angles, out=padded[..., 1:n + 1, :, 0])
    np.cos(angles, out=padded[..., 1:n + 1, :, 1])
    np.multiply(spec.velocity_scale, velocities,
                out=padded[..., 1:n + 1, :, 2])
    padded = padded.reshape(*lead, n + 2, width)
  else:
    features = xp.stack(
        [xp.sin(angles), xp.cos(angles), spec.velocity_scale * velocities],
        axis=-1,
    ).reshape(*lead, n, width)
    padded = _zero_pad(features, 1, 1, axis=-2)
  around = padded
  if spec.frozen_neighbours:  # every neighbour's hinges at rest, still
    at_rest = np.broadcast_to(np.array([0.0, 1.0, 0.0], padded.dtype),
                              (*lead, n, n_hinges, N_LEG_FEATURES))
    around = _zero_pad(xp.asarray(at_rest).reshape(*lead, n, width), 1, 1,
                       axis=-2)
  return xp.concatenate([around[..., :n, :], padded[..., 1:n + 1, :],
                         around[..., 2:, :]], axis=-1)


def mlp(params: MLPParams, inputs):
  """tanh(tanh(inputs @ w1 + b1) @ w2 + b2): (..., N, I) -> (..., N, O)
  for weights with the same leading axes (...)."""
  xp = array_namespace(inputs, *params)
  if xp is np:  # the same numbers, in place: fewer arrays made a step
    hidden = inputs @ params.w1
    hidden += params.b1[..., None, :]
    outputs = np.tanh(hidden, out=hidden) @ params.w2
    outputs += params.b2[..., None, :]
    return np.tanh(outputs, out=outputs)
  hidden = xp.tanh(inputs @ params.w1 + params.b1[..., None, :])
  return xp.tanh(hidden @ params.w2 + params.b2[..., None, :])


def _input_builder(genes: Genes, spec: ControllerSpec):
  """inputs(angles, velocities, phase, contact) -> (..., N, n_inputs(spec)):
  the paper's observations, then the phase input's (none if phase is None),
  then the contact's."""
  phase_input = PHASE_INPUTS[spec.phase_input]
  per_leg = OSCILLATORS[spec.oscillator].per_leg

  def inputs(angles, velocities, phase, contact):
    paper = observations(angles, velocities, spec)
    xp = array_namespace(paper)
    extra = []
    if per_leg:  # (..., N, 2): sin L, sin R, cos L, cos R
      extra += [xp.sin(phase), xp.cos(phase)]
    elif phase is not None:
      references = phase_input.references(genes, spec, phase)
      if references is None:
        extra += [xp.sin(phase)[..., None], xp.cos(phase)[..., None]]
      else:
        offset = angles - references
        extra.append(xp.stack([xp.sin(offset), xp.cos(offset)], axis=-1)
                     .reshape(*offset.shape[:-1], 2 * N_SIDES))
    if FOOT_CONTACT[spec.foot_contact]:
      extra.append(contact)
    if not extra:
      return paper
    return xp.concatenate([paper, *[xp.asarray(e).astype(paper.dtype)
                                    for e in extra]], axis=-1)

  return inputs


def init(genome, spec: ControllerSpec, n_segments: int, hinges: int = 1
         ) -> State:
  """The controller's State at the start of a trial, for a genome
  (..., genome_size(spec, hinges)) driving n_segments segments of hinges
  driven hinges a leg: the oscillator's own start, or with
  spec.start_phase_seed >= 0 phases drawn from that seed (the same for
  every genome of a batch)."""
  genes = split_genes(genome, spec, hinges)
  phases = OSCILLATORS[spec.oscillator].initial(genes, spec, n_segments)
  if spec.start_phase_seed >= 0:
    drawn = np.random.default_rng(spec.start_phase_seed).uniform(
        0.0, 2 * np.pi, phases.shape[len(_lead(genes)):]).astype(np.float32)
    xp = _xp(genes)
    phases = xp.broadcast_to(xp.asarray(drawn), phases.shape)
  return State(phases)


def step(genome, spec: ControllerSpec, state: State,
         observation: Observation):
  """One control step: (commands (..., N, 2 H) in [-1, 1], the next State).

  Args:
    genome: (..., genome_size(spec, H)), H the hinges a leg, which the
      observation's angles (..., N, 2 H) tell.
    spec: the controller setting.
    state: from ``init`` or the previous step.
    observation: the body now.
  """
  genes = split_genes(genome, spec, observation.angles.shape[-1] // N_SIDES)
  phase, phases = OSCILLATORS[spec.oscillator].phases(genes, spec, state,
                                                      observation)
  commands = LAWS[spec.law].commands(genes, spec, observation, phase)
  return commands, State(phases)
