"""The solvers of Theorem H.1 a user can choose, and the closed set of their statuses.

cvxpy's statuses (``cvxpy.settings``: optimal, optimal_inaccurate, infeasible, ...) and the
structured IPM's own ways of stopping (:mod:`lmi.ipm`) share one vocabulary, so that no caller
parses a status string. The values are the strings the design JSON has always carried
(``solver.status``). A solver's own words on a failure (cvxpy's advice with a SolverError)
travel separately, as a detail.
"""
from __future__ import annotations

import enum

class Solver(enum.StrEnum):
    """The solvers of Theorem H.1, one spelling everywhere (``--solver``, the design JSON's
    ``solver.name``): our structured IPM (falling back to Clarabel, then SCS, when it cannot
    certify an optimum), or cvxpy's statement of the problem solved by Clarabel (falling back
    to SCS) or by SCS alone."""

    IPM = "ipm"
    CLARABEL = "clarabel"
    SCS = "scs"

    @property
    def cvxpy_name(self) -> str:
        """cvxpy's name of the solver (``problem.solve(solver=...)``); the IPM is ours."""
        if self is Solver.IPM:
            raise ValueError("the structured IPM is not a cvxpy solver")
        return self.value.upper()


#: the solvers a user can choose (``--solver``)
SOLVERS = tuple(s.value for s in Solver)


class SolverStatus(enum.StrEnum):
    """How a solve ended. Only :attr:`OPTIMAL` is an answer; see the groups below."""

    OPTIMAL = "optimal"
    OPTIMAL_INACCURATE = "optimal_inaccurate"
    INFEASIBLE = "infeasible"
    INFEASIBLE_INACCURATE = "infeasible_inaccurate"
    UNBOUNDED = "unbounded"
    UNBOUNDED_INACCURATE = "unbounded_inaccurate"
    INFEASIBLE_OR_UNBOUNDED = "infeasible_or_unbounded"
    USER_LIMIT = "user_limit"
    SOLVER_ERROR = "solver_error"           # the solver raised (cvxpy's SolverError)
    MAX_ITER = "max_iter"                   # IPM: out of iterations
    STALLED = "stalled"                     # IPM: no progress in the residuals
    NUMERICAL = "numerical"                 # IPM: a scaling or an LMI at x failed

    @classmethod
    def of(cls, status: str) -> "SolverStatus":
        """The member for a cvxpy status string (``problem.status``)."""
        try:
            return cls(str(status))
        except ValueError:
            raise ValueError(f"unknown solver status {status!r}") from None

    @property
    def solved(self) -> bool:
        """A usable optimum (possibly to reduced accuracy)."""
        return self in SOLVED

    @property
    def infeasible(self) -> bool:
        """A certificate that no point meets the LMIs (possibly to reduced accuracy)."""
        return self in INFEASIBLE

    @property
    def inaccurate(self) -> bool:
        return self in INACCURATE


#: an optimum, exact or to the solver's reduced accuracy
SOLVED = frozenset({SolverStatus.OPTIMAL, SolverStatus.OPTIMAL_INACCURATE})
#: a certificate of infeasibility
INFEASIBLE = frozenset({SolverStatus.INFEASIBLE, SolverStatus.INFEASIBLE_INACCURATE})
#: a certificate of unboundedness (the LMIs' dual infeasible)
UNBOUNDED = frozenset({SolverStatus.UNBOUNDED, SolverStatus.UNBOUNDED_INACCURATE})
#: a certificate either way: retrying another solver cannot change the verdict
CERTIFIED = INFEASIBLE | UNBOUNDED | {SolverStatus.INFEASIBLE_OR_UNBOUNDED}
#: to the solver's reduced accuracy
INACCURATE = frozenset({SolverStatus.OPTIMAL_INACCURATE, SolverStatus.INFEASIBLE_INACCURATE,
                        SolverStatus.UNBOUNDED_INACCURATE})
#: the solver stopped without any certificate
TROUBLE = frozenset(SolverStatus) - SOLVED - CERTIFIED
