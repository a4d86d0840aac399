"""The engine: crank kinematics, gas pressure, the piston's equations of motion, the cycle as
a stepper over a residual model, and the results it records.

- ``kinematics``, ``gas``, ``dynamics``: the crank slider, the cylinder pressure, the piston;
- ``state``: the typed crank and step state; ``models``: the rigid- and elastic-skirt
  residual models; ``cycle``: the stepper and the cycles; ``results``: the recorder;
- ``tolerances``: the stepper's settings, with their reasons.
"""
