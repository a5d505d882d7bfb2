"""Co-simulation of the gait-generator FMU against the DART HRP-4 plant (see README)."""

#: the whole-body controllers of the plant (``PlantConfig.controller``, scenario ``[plant] controller``);
#: here so that scenario files can be validated without importing dartpy
CONTROLLERS: tuple[str, ...] = ("velocity", "torque")
