"""The vehicles as FMI 2.0 co-simulation FMUs (pythonfmu), and their host on the bus.

``skyground_quadrotor.py`` and ``skyground_rover.py`` are pythonfmu slave scripts: each
wraps the project's own step function (:func:`vehicles.quadrotor.step`,
:func:`vehicles.rover.step`) behind FMI variables. ``skyground fmu build quadrotor -o DIR``
packs them (:mod:`vehicles.fmu.build`); docs/fmi.md lists their variables.
"""
