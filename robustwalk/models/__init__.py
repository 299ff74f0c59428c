"""MABEL dynamic models: the 6-DOF design model (3.1)-(3.13) and the 13-DOF detailed model
(3.14)-(3.26)."""

import enum


class ModelName(enum.StrEnum):
    """The two models by name, as every command's ``--model`` and every record spell them."""

    DETAILED = "detailed"  # (3.14)-(3.26): the robot
    DESIGN = "design"  # (3.1)-(3.13)


#: the two models' names (the detailed model, the robot, first: the default of the commands
#: that walk the robot)
MODELS = tuple(m.value for m in ModelName)
