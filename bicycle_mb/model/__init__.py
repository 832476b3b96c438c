"""The nonlinear model: conventions, parameter sets, the Pinocchio tree, the rolling contact, the
constrained dynamics (reference KKT path and integrated system) and their compiled kernels.

Reading order: :mod:`.conventions` (axes, signs, coordinate names), :mod:`.parameters` (the 26
symbols of Table 1, file readers), :mod:`.tree` (Pinocchio model), :mod:`.contact` (knife-edge
geometry, constraint rows, velocity-product terms), :mod:`.dynamics` (types and the KKT reference
``Bicycle.evaluate``), :mod:`.reduced_ode` (the null-space first-order system), :mod:`.kernels`.
Nothing is imported here, so that light layers (the analytic coefficients) do not load Pinocchio.
"""
