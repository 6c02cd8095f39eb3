"""Instance families, importers and the committed instance library.

Importing this package registers every family module (one module a family).
"""

from . import arcs, crossing, ellipse, lines, mixed, spiral, waves  # noqa: F401  (registration)
from .registry import FAMILIES, generate, instance_name

__all__ = ["FAMILIES", "generate", "instance_name"]
