"""The simulator's settings: integration, step counting and failure detection (see
:mod:`robustwalk.simulator` for what each limit decides, and ``docs/model.md`` for the
measurements behind them)."""
from __future__ import annotations

import dataclasses
import enum
from dataclasses import dataclass

import numpy as np

from robustwalk import layout as L
from robustwalk.models import ModelName
from robustwalk.params import SAMPLE_PERIOD

#: the most integration steps per sample period (``with_step``): finer is hours per walk
MAX_SUBSTEPS = 4096


class Integrator(enum.StrEnum):
    """The detailed model's integrators (docs/model.md, "Integration"), as ``walk
    --integrator`` and every stored protocol spell them."""

    RK4 = "rk4"  # classical RK4 on the contact-rate rule: the reference
    ETDRK4 = "etdrk4"  # exponential RK4, the toes' LuGre damping exact (models.exponential_step)


#: the detailed model's integrators by name
INTEGRATORS = tuple(i.value for i in Integrator)
#: each integrator's steps per sample period unless set (0.125 ms and 1 ms)
DEFAULT_DETAILED_SUBSTEPS = {Integrator.RK4: 8, Integrator.ETDRK4: 1}
#: the P code of each (``layout.G_INTEGRATOR``)
INTEGRATOR_CODES = {Integrator.RK4: L.INTEGRATOR_RK4, Integrator.ETDRK4: L.INTEGRATOR_ETDRK4}


@dataclass(frozen=True)
class SimOptions:
    """Integration, step-counting and failure-detection settings."""

    sample_period: float = SAMPLE_PERIOD  # s, Sec. 2.4
    design_substeps: int = 1  # RK4 steps per sample, design model
    detailed_integrator: str = Integrator.RK4  # the detailed model's (Integrator)
    detailed_substeps: int | None = None  # its steps per sample (None: the integrator's
    #                                        DEFAULT_DETAILED_SUBSTEPS)
    friction_limit: float = 1.0  # design model: |F_t / F_n| beyond this is a slip
    min_normal_force: float = 0.0  # N, design model: a stance-toe F_n at or below it ends the
    #                               walk unloaded (-inf: a reflex design reads F_n itself)
    slip_distance: float = 0.02  # m, detailed model: stance-toe slide that counts as a slip...
    slip_saturation: float = 0.9  # ...with |d| at least this fraction of alpha_h0/sigma_h0 (3.25)
    min_hip_height: float = 0.5  # m above the ground under the hip: below it the robot fell
    max_torso_angle: float = 1.2  # rad, |q_T| beyond it the robot fell
    min_step_time: float = 0.1  # s: a touchdown earlier in the step does not end it (a quarter
    #                             of the gait period)
    min_swing_travel: float = 0.1  # m the swing toe must have moved forward in the step (a
    #                                quarter of the gait's 0.39 m step length)
    max_stance_flight: float = 0.04  # s the stance toe may have been off the ground at the
    #                                   touchdown that ends its step (see the module docstring)
    step_period: float = 0.41  # s, the stored gait's period (0.409 s): the time limits' unit
    stall_periods: float = 4.0  # a step longer than this many gait periods ends the run stalled
    trip_impulse: float = 1.0  # N s of riser corners on the shins in a step that block a leg
    #                            (a fifth of a swinging leg's ~5 kg m/s; trips measured 76-80 N s,
    #                            a graze that closes the switch for 1 ms 0.0015 N s)
    record: bool = True
    compiled: bool = True  # run CompiledController kernels in the compiled sample loop

    def __post_init__(self):
        if self.detailed_integrator not in INTEGRATORS:
            raise ValueError(f"unknown integrator {self.detailed_integrator!r}: expected one of "
                             f"{', '.join(INTEGRATORS)}")
        object.__setattr__(self, "detailed_integrator", Integrator(self.detailed_integrator))

    @property
    def integrator_code(self) -> float:
        """The detailed model's integrator as P codes it (``layout.G_INTEGRATOR``)."""
        return INTEGRATOR_CODES[self.detailed_integrator]

    def with_integrator(self, integrator: str | None) -> "SimOptions":
        """These options with the detailed model's integrator (None keeps it) at its own
        default step."""
        if integrator is None:
            return self
        return dataclasses.replace(self, detailed_integrator=integrator, detailed_substeps=None)

    def integration(self, model: str) -> dict:
        """How ``model`` is integrated, as a stored protocol records it."""
        if model == ModelName.DESIGN:
            return {"integrator": "rk4", "step_s": self.integration_step(model)}
        return {"integrator": str(self.detailed_integrator),
                "step_s": self.integration_step(model)}

    @property
    def stall_time(self) -> float:
        """Longest step (s) before a run that asked for steps ends ``stalled``."""
        return self.stall_periods * self.step_period

    def substeps(self, model: str) -> int:
        """Integration steps per sample period on ``model`` ("design" or "detailed")."""
        if model == ModelName.DESIGN:
            return self.design_substeps
        if self.detailed_substeps is None:
            return DEFAULT_DETAILED_SUBSTEPS[self.detailed_integrator]
        return self.detailed_substeps

    def integration_step(self, model: str) -> float:
        """The integration step (s) on ``model``."""
        return self.sample_period / self.substeps(model)

    def refined(self, model: str, factor: int) -> "SimOptions":
        """These options with ``model``'s integration step divided by ``factor``: the one way
        a verdict is checked at a finer step."""
        if not (isinstance(factor, (int, np.integer)) and factor >= 1):
            raise ValueError(f"the refinement factor must be an integer >= 1, not {factor!r}")
        return self._with_substeps(model, self.substeps(model) * int(factor))

    def with_step(self, model: str, dt: float | None) -> "SimOptions":
        """These options with ``model``'s integration step set to ``dt`` (s; None keeps it), a
        whole fraction of the sample period: 1 to :data:`MAX_SUBSTEPS` equal steps. Raises
        ValueError otherwise."""
        if dt is None:
            return self
        per_sample = self.sample_period / dt
        n = int(round(per_sample))
        if n < 1 or abs(per_sample - n) > 1e-6 * per_sample or n > MAX_SUBSTEPS:
            raise ValueError(f"--dt must divide the {self.sample_period * 1e3:g} ms sample period "
                             f"into 1 to {MAX_SUBSTEPS} equal steps, not {dt!r}")
        return self._with_substeps(model, n)

    def _with_substeps(self, model: str, n: int) -> "SimOptions":
        field_name = "design_substeps" if model == ModelName.DESIGN else "detailed_substeps"
        return dataclasses.replace(self, **{field_name: n})
