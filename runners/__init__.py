"""Solvers and baselines, one module a runner."""
