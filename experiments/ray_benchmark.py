"""The engine c on Ray actors beside its threads, against bare batch
stepping, and a projection of Ray's throughput to more cores.

For each body of ``benchmark.C_BODIES`` (the paper's; the weak-hip stepping
body) and N in (1, --actors), interleaved generation by generation on the
same trials: bare batch stepping of the model on N threads (fixed
controls, and the trials' own controls step by step; no controller), the
engine c's GA generation on N threads, and on N local Ray actors; physics
steps per second and the share of the trials' bare stepping.

Then the cost of a sub-batch on Ray: the round trip of a 1-step trial of
1, 10 and 100 genomes on one actor less its local time (the transfer and
the scheduling), and the driver's cost per actor of one call to all of
them. A generation of P trials of t seconds each on A actors then takes
about P t / A + o + c A (o the round trip, c the per-actor cost), which
gives the projected throughput and efficiency at 16, 64 and 256 cores.

    python -m experiments.ray_benchmark                 # 2 actors
    python -m experiments.ray_benchmark --actors 4 --population 200
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import time

import numpy as np

from experiments import benchmark

PROJECTED_CORES = (16, 64, 256)


def parse_args(argv=None) -> argparse.Namespace:
  parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
  add = parser.add_argument
  add('--actors', type=int, default=2)
  add('--segments', type=int, default=8)
  add('--population', type=int, default=20)
  add('--steps', type=int, default=500, help='control steps per trial')
  add('--generations', type=int, default=3,
      help='generations timed after the first (default %(default)s)')
  add('--address', help="a Ray cluster's address (default: a local Ray)")
  args = parser.parse_args(argv)
  # benchmark._config reads the physics flags.
  from centipede.config import BodySpec
  defaults = BodySpec()
  args.torso, args.iterations = defaults.torso_proxy, defaults.solver_iterations
  args.substeps, args.engine = defaults.substeps, 'c'
  return args


def body_configs(args):
  """(label, config) of each of benchmark.C_BODIES at the flags' size."""
  from centipede.config import ControllerSpec
  for label, fields in benchmark.C_BODIES.items():
    config = benchmark._config(args.segments, args.population, args.steps,
                               args)
    body = dataclasses.replace(config.body, engine='c',
                               **dict(field for field in fields if field))
    ctrl = (ControllerSpec(oscillator='coupled', foot_contact=True)
            if body.stepping_legs else ControllerSpec())
    yield label, dataclasses.replace(config, body=body, controller=ctrl)


def time_generations(config, n_timed: int, workers: dict, after) -> float:
  """The median seconds of config's generation on workers (threads= or
  actors=) over n_timed calls after the first, after(population) run
  untimed after each."""
  import jax

  from centipede import evolution, ga, parallel, ray_trials
  mesh = parallel.population_mesh(1)
  run_generation = evolution.compile_generation(config, mesh, **workers)
  state = parallel.put_replicated(
      ga.init(jax.random.key(config.seed), evolution.n_genes(config),
              config.ga), mesh)
  state, _ = run_generation(state)
  jax.block_until_ready(state)
  times = []
  for _ in range(max(1, n_timed)):
    start = time.perf_counter()
    state, _ = run_generation(state)
    jax.block_until_ready(state)
    times.append(time.perf_counter() - start)
    after(np.asarray(state.population))
  ray_trials.close_all()  # the actors' CPUs, for the next measurement
  return statistics.median(times)


def sub_batch_costs(config, address) -> dict[str, float]:
  """Seconds: the round trip of a 1-step trial of 1, 10 and 100 genomes on
  one actor less their local time, and the driver's cost per actor of one
  call to as many actors as the session has CPUs (medians of 5)."""
  from centipede import controller, engine_c, ray_trials
  short = config.replace('task.n_steps', 1)
  remote = ray_trials.RayTrials(short, 1, address)
  local = engine_c.Trials(short.body, short.task, short.controller, 1)
  n_genes = controller.genome_size(short.controller, short.body.leg_hinges)
  costs = {}
  for size in (1, 10, 100):
    genomes = np.zeros((size, n_genes), np.float32)
    remote.scores(genomes)  # the actor's first call builds its engine
    local.run(genomes)
    samples = []
    for _ in range(5):
      start = time.perf_counter()
      remote.scores(genomes)
      middle = time.perf_counter()
      local.run(genomes)
      samples.append((middle - start) - (time.perf_counter() - middle))
    costs[f'round trip, {size} genome(s)'] = statistics.median(samples)
  remote.close()
  import ray
  count = int(ray.cluster_resources().get('CPU', 1))
  many = ray_trials.RayTrials(short, count, address)
  many.pids()
  samples = []
  for _ in range(5):
    start = time.perf_counter()
    many.pids()
    samples.append((time.perf_counter() - start) / count)
  costs['driver, per actor'] = statistics.median(samples)
  many.close()
  return costs


def projection(trial_s: float, population: int, steps: int,
               costs: dict[str, float]) -> list[str]:
  """Lines: the projected throughput and efficiency at PROJECTED_CORES
  actors of a generation of population trials of trial_s seconds each."""
  round_trip = costs['round trip, 100 genome(s)']
  per_actor = costs['driver, per actor']
  lines = []
  for cores in PROJECTED_CORES:
    ideal = population * trial_s / cores
    seconds = ideal + round_trip + per_actor * cores
    lines.append(f'  {cores} cores, population {population}: a generation '
                 f'{seconds:.3f} s, {population * steps / seconds:,.0f} '
                 f'physics steps/s, {ideal / seconds:.0%} of ideal')
  return lines


def main(argv=None) -> None:
  args = parse_args(argv)
  from centipede import provenance, ray_trials
  ray_trials.connect(args.address)
  print(f'{provenance.cpu_model()} {provenance.cpu_kind()}, '
        f'{time.strftime("%Y-%m-%d")}: population {args.population}, '
        f'{args.steps} control steps; physics steps/s, medians of '
        f'{args.generations}')
  trial_s = None
  for label, config in body_configs(args):
    for n in sorted({1, args.actors}):
      bare = benchmark.BareStepping(config, n)
      rates = {}
      for name, workers in (('threads', {'threads': n}),
                            ('actors', {'actors': n,
                                        'address': args.address})):
        seconds = time_generations(config, args.generations, workers,
                                   bare.measure)
        rates[name] = benchmark._rate(config, seconds)
        if name == 'actors' and n == 1 and label.startswith('paper'):
          trial_s = seconds / config.ga.population_size
      fixed, same = bare.rates()
      print(f'{label}, {n}: bare {fixed:,.0f} (fixed controls), {same:,.0f} '
            f"(the trials' controls); {n} thread(s) {rates['threads']:,.0f} "
            f'({rates["threads"] / same:.2f} of the trials\' bare); {n} '
            f'actor(s) {rates["actors"]:,.0f} ({rates["actors"] / same:.2f})',
            flush=True)
  config = next(body_configs(args))[1]
  costs = sub_batch_costs(config, args.address)
  print('sub-batch costs: ' + ', '.join(f'{name} {seconds * 1e3:.1f} ms'
                                        for name, seconds in costs.items()))
  print('projection (the paper body; P t / A + round trip + per actor x A):')
  steps = config.task.n_steps * config.body.substeps
  for line in projection(trial_s, 1024, steps, costs):
    print(line)


if __name__ == '__main__':
  main()
