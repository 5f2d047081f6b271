"""The model's terms compiled with numba (:mod:`.terms`): the same equations as the numpy
functions of :mod:`mjtrack.model`, which stay the readable reference the kernels are tested
against. Importing this package imports numba; nothing in :mod:`mjtrack.model` does."""
