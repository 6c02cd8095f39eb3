"""Solvers and baselines, one module a runner, behind the contract of ``base.py``.

Importing this package registers every runner module. Further modules (for example test
doubles or site-specific solvers) are imported from the comma-separated module names in the
environment variable ``BENDBENCH_RUNNER_MODULES``.
"""

import importlib
import os

from . import (  # noqa: F401  (registration)
    alternate,
    bonmin,
    cbc,
    copt,
    corner,
    cplex,
    glpk,
    greedy,
    gurobi,
    highs,
    ipopt,
    lns,
    multistart,
    scip,
    shot,
    smooth_complex,
    xpress,
)
from .base import RUNNERS, Kind, RawResult, Runner, SolveRequest, Status, register

for _mod in filter(None, os.environ.get("BENDBENCH_RUNNER_MODULES", "").split(",")):
    importlib.import_module(_mod.strip())

__all__ = ["RUNNERS", "Kind", "RawResult", "Runner", "SolveRequest", "Status", "register"]
