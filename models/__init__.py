"""Formulations of the cross-field problem, one Pyomo model a module.

Importing this package registers every formulation module; ``build(name, instance, **options)``
validates the options and builds the model.
"""

from typing import Any

import pyomo.environ as pyo

from bendbench.ground.instance import Instance
from bendbench.ground.solution import Solution

from . import (  # noqa: F401
    milp,
    minlp_cubic,
    minlp_l1,
    miqp_exact,
    miqp_gauge,
    miqp_mccormick,
    qp_polish,
)
from .common import FORMULATIONS, Formulation, get_formulation, make, resolve_options


def build(name: str, inst: Instance, solution: Solution | None = None,
          **options: Any) -> pyo.ConcreteModel:
    """Build formulation ``name`` on ``inst`` (options validated, defaults filled in);
    ``solution`` gives a fixed-jump formulation (``qp_polish``) its jumps."""
    return make(get_formulation(name), inst, options, solution)


__all__ = ["FORMULATIONS", "Formulation", "build", "get_formulation", "make", "resolve_options"]
