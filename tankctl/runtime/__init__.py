"""The runtime: the loop, its clock, safety, controller, supervisor, and the assembly of a run."""
