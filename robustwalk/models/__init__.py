"""MABEL dynamic models: the 6-DOF design model (3.1)-(3.13) and the 13-DOF detailed model (3.14)-(3.26)."""

#: the two models by name, as every command's ``--model`` takes them (the detailed model, the
#: robot, first: the default of the commands that walk the robot)
MODELS = ("detailed", "design")
