"""The reflexes' parameters, optimised on the design model as the thesis designs them, and on
the detailed model over scenario sets:

* :mod:`~robustwalk.reflexes.theta_sd`: the step-down controller's Theta^SD (5.8), Sec. 5.2.3,
  (5.9)-(5.14) for a 20 cm drop (``python -m robustwalk.reflexes.optimise_step_down``);
* :mod:`~robustwalk.reflexes.theta_su`: the step-up controller's Theta^SU (6.1), Sec. 6.1,
  (5.9)-(5.14) and (6.2) for a 10 cm rise (``python -m robustwalk.reflexes.optimise_step_up``);
* :mod:`~robustwalk.reflexes.theta_rc`: the recovery controller's Theta^RC (6.6), Sec. 6.2.1,
  from the detailed model's late trip (``python -m robustwalk.reflexes.optimise_recovery``);
* :mod:`~robustwalk.reflexes.surface`: the rule all three walk their step by (S^H alone, the
  landing spring free at t1's impact, (5.11)-(5.12) where the reflex could meet them);
* :mod:`~robustwalk.reflexes.theta_search`: the COBYLA search the three designs share;
* :mod:`~robustwalk.reflexes.detailed_protocol`: ``--protocol detailed``, one mechanism for
  all three: the scenario sets by rule, the whole fsm walked on the detailed model through
  the reflex step and the step after it, the figures and their substitutes;
* :mod:`~robustwalk.reflexes.detailed_search`: its search (a seeded Sobol stage, then COBYLA),
  the stored result and its regeneration (``--check --protocol detailed``).

The controllers that walk these parameters are in :mod:`robustwalk.controllers`; the results
are package data (``robustwalk/data/step_down.json``, ``step_up.json``, ``recovery.json``; the
detailed protocol's ``*.detailed.json``, which the fsm walks by default).
"""
