"""bendbench: a solver benchmark for sketch cross fields.

The package's floors (README, "Where things are"): ``ground`` (errors, JSON, instances,
solutions, the energy, option types), ``algorithms`` (polish, descent, greedy, the complex
field, LNS, brute force), ``models`` (formulations, the vectorised builder), ``runners`` (one
adapter per solver or baseline, child-process isolation), ``harness`` (suites, cells, records,
verification, the report) and ``cli`` on top; each imports only the floors below it.
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("bendbench")
except PackageNotFoundError:  # run from a source tree that was never installed
    __version__ = "0+unknown"
