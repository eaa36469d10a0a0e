"""The ROS-free core (numba): each equation once (``equations``, the variants in ``variants``,
the transcendentals in ``mathfn``), the loops that run them (``kernels``: the per-arm loop, the
SIMD block loop, the nodes' single step), the ensemble engine (``engine``), one arm stepped by
the nodes (``stepper``), the objects' start and random numbers (``objects``), Eq. (9)'s
bookkeeping (``following``), the names of the model's choices (``names``), the parameters
(``params``), the package's data folders (``paths``) and the resolution of parameter files
(``config``, the one place that switches a variant), and how all of it is compiled and cached
(``jit``)."""
