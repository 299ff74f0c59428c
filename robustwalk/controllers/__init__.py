"""Controllers: Bezier virtual constraints (Sec. 5.1), the virtual compliance (5.7), the
regular-walking controller (7.1), the reflexes and the finite-state machine (Chs. V-VII) and the
outer loop (App. H), one per module; ``controllers.registry.make_controller`` builds one by
name from the table ``controllers.registry.REGISTRY``.

Importing the package loads no controller: the interface the simulator calls
(:mod:`robustwalk.controllers.interface`) comes without them, and so does the kernel cache's
view of what the simulator's compiled code depends on.
"""
