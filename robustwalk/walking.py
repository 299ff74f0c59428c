"""The walk library's earlier name, kept so that code written against it still imports: the
library is :mod:`robustwalk.walkspec` (``WalkSpec``, ``walk``, ``run_walk``)."""

from robustwalk.controllers.outer_design import DesignFileError
from robustwalk.walkspec import (MAX_STEPS, Walk, WalkRun, WalkSpec, run_walk, walk,
                                 walk_summary)

#: the outer-loop design file's one exception (``controllers.outer_design``), by its old name
GainFileError = DesignFileError

__all__ = ["WalkSpec", "walk", "run_walk", "Walk", "WalkRun", "walk_summary", "MAX_STEPS",
           "GainFileError"]
