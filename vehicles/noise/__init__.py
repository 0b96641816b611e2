"""Seeded noise and disturbance models (docs/vehicles.md, "Realism models").

One module per concern: :mod:`~vehicles.noise.gauss_markov` (the first-order process),
:mod:`~vehicles.noise.imu`, :mod:`~vehicles.noise.mocap`, :mod:`~vehicles.noise.thrust`,
:mod:`~vehicles.noise.drag`, :mod:`~vehicles.noise.wind`, :mod:`~vehicles.noise.delay`
(command latency). Pure functions of their inputs; every draw comes from the
``numpy.random.Generator`` passed in, and a model whose parameters are all zero draws
nothing and returns its input unchanged. Profiles: :mod:`vehicles.realism`.
"""
