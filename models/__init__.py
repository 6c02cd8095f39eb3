"""Formulations of the cross-field problem, one Pyomo model a module.

Importing this package registers every formulation module; ``build(name, instance, **options)``
validates the options and builds the model.
"""

from typing import Any

import pyomo.environ as pyo

from bendbench.ground.instance import Instance

from . import milp, minlp_cubic, minlp_l1, miqp_exact, miqp_mccormick, qp_polish  # noqa: F401
from .common import FORMULATIONS, Formulation, ModelClass, get_formulation, resolve_options


def build(name: str, inst: Instance, **options: Any) -> pyo.ConcreteModel:
    """Build formulation ``name`` on ``inst`` (options validated, defaults filled in)."""
    return get_formulation(name).build(inst, **options)


__all__ = ["FORMULATIONS", "Formulation", "ModelClass", "build", "get_formulation",
           "resolve_options"]
