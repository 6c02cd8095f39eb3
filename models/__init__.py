"""Formulations of the cross-field problem, one Pyomo model a module."""
