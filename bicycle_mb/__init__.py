"""bicycle_mb: a nonlinear multibody Whipple bicycle verified against Meijaard et al. (2007).

Subpackages by layer, each importing only the ones before it (``errors`` is shared by all):
``model`` (conventions, parameters, Pinocchio tree, rolling contact, dynamics, kernels) ->
``linear`` (analytic coefficients, eigenvalues, numerical linearization) -> ``motion`` (scenarios,
simulation, results) -> ``verification`` -> ``figures`` -> ``cli``.

The public API is listed in ``__all__``.  The names that need Pinocchio and numba (``Bicycle``,
``simulate``, ``linearize``, ``verify`` ...) are imported on first use, so that ``import bicycle_mb``
and the light commands stay fast.
"""

from __future__ import annotations

import importlib

from .errors import BicycleError, ConfigurationError, ParameterError, ScenarioError
from .linear.analytic import LinearCoefficients, benchmark_coefficients
from .model.conventions import COORDINATE_NAMES
from .model.parameters import BicycleParameters, load_model

__version__ = "0.1.0"

#: Public names imported on first use: name -> module.
_LAZY = {
    "Bicycle": "bicycle_mb.model.dynamics",
    "Loads": "bicycle_mb.model.dynamics",
    "State": "bicycle_mb.model.dynamics",
    "Evaluation": "bicycle_mb.model.dynamics",
    "ReducedODE": "bicycle_mb.model.reduced_ode",
    "eigenvalues": "bicycle_mb.linear.eigen",
    "characteristic_speeds": "bicycle_mb.linear.eigen",
    "linearize": "bicycle_mb.linear.linearize",
    "Linearization": "bicycle_mb.linear.linearize",
    "simulate": "bicycle_mb.motion.simulate",
    "SimulationResult": "bicycle_mb.motion.result",
    "load_scenario": "bicycle_mb.motion.scenario",
    "verify": "bicycle_mb.verification.verify",
    "steady_turns": "bicycle_mb.motion.steady_turn",
    "SteadyTurn": "bicycle_mb.motion.steady_turn",
    "SteadyTurnError": "bicycle_mb.motion.steady_turn",
    "linearize_turn": "bicycle_mb.motion.turn_linearization",
    "TurnLinearization": "bicycle_mb.motion.turn_linearization",
    "turn_family": "bicycle_mb.motion.turn_family",
    "TurnFamily": "bicycle_mb.motion.turn_family",
    "bifurcations": "bicycle_mb.motion.turn_family",
}

__all__ = [
    "BicycleError",
    "BicycleParameters",
    "COORDINATE_NAMES",
    "ConfigurationError",
    "LinearCoefficients",
    "ParameterError",
    "ScenarioError",
    "benchmark_coefficients",
    "load_model",
    *_LAZY,
]


def __getattr__(name: str):
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'bicycle_mb' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(__all__))
