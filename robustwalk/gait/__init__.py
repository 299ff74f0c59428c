"""The regular-walking gait: a periodic orbit of the design model under the ``rw`` controller
(Sec. 5.1.1, 7.1), one topic per module:

* :mod:`~robustwalk.gait.record`: the gait record (virtual constraints, feedforward table,
  fixed point, figures) and its JSON file; the stored gait is package data;
* :mod:`~robustwalk.gait.section`: the Poincare section, the map P, the impact-compatible
  coefficients, Newton shooting for the fixed point and the map's Jacobian;
* :mod:`~robustwalk.gait.metrics`: the orbit's figures (speed, costs, forces, clearance) and
  the verification of a stored gait;
* :mod:`~robustwalk.gait.constraints`: the design limits of the optimisation, written once;
* :mod:`~robustwalk.gait.start`: where walks start, on either model;
* :mod:`~robustwalk.gait.optimize`: the parameter optimisation;
* :mod:`~robustwalk.gait.robustness`: a step onto higher or lower ground walked from a
  post-impact state, with the figures of the Ch. V-VI design-model optimisations;
* ``python -m robustwalk.gait --check | --optimize`` (:mod:`robustwalk.gait.__main__`).

The reflexes' parameters, optimised on the design model with the gait's section and
:mod:`~robustwalk.gait.robustness`, are :mod:`robustwalk.reflexes`; their commands keep their
places here (``robustwalk.reflexes.optimise_step_up``, ``robustwalk.reflexes.optimise_step_down``,
``robustwalk.reflexes.optimise_recovery``).

Only the record is imported here, so that the rollouts can use the section and the map
without the optimiser.
"""

from robustwalk.gait.record import GAIT_PATH, Gait, GaitFileError, load_gait

__all__ = ["GAIT_PATH", "Gait", "GaitFileError", "load_gait"]
