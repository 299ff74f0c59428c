"""MABEL dynamic models: the 6-DOF design model (3.1)-(3.13) and the 13-DOF detailed model (3.14)-(3.26)."""
