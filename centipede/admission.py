"""A pyribs scheduler that adds to its archives only the genomes it is
told to admit: how a gait map keeps out a genome whose cell does not hold
(``gait_map.unstable_rows``). Imported only once pyribs is known to be
installed (the ``qd`` extra).

    scheduler = admission.AdmittingScheduler(archive, emitters)
    genomes = scheduler.ask()
    scheduler.admit = admit        # bool[B]; None (the default) admits all
    scheduler.tell(objective, measures)
"""

from __future__ import annotations

import numpy as np
from ribs.schedulers import Scheduler

# What an emitter is told of a refused genome's improvement: below any
# other's, so that every ranking puts it last.
REFUSED_VALUE = -1e9


class AdmittingScheduler(Scheduler):
  """A ``ribs.schedulers.Scheduler`` whose next ``tell`` adds to the
  archive (and the result archive) only the solutions that ``admit``
  (bool[B], or None for all) marks, then clears it. The others reach their
  emitters as not added (status 0) with the value REFUSED_VALUE."""

  def __init__(self, *args, **kwargs):
    super().__init__(*args, **kwargs)
    self.admit = None

  def _add_to_archives(self, data):
    admit, self.admit = self.admit, None
    if admit is None or np.all(admit):
      return super()._add_to_archives(data)
    admit = np.asarray(admit, bool)
    status = np.zeros(len(admit), np.int32)
    value = np.full(len(admit), REFUSED_VALUE)
    if admit.any():
      added = super()._add_to_archives(
          {name: None if array is None else array[admit]
           for name, array in data.items()})
      status[admit], value[admit] = added['status'], added['value']
    return {'status': status, 'value': value}
