"""The ground floor: errors, strict JSON, instances, solutions, the energy, option types.

Imports numpy and scipy only (and nothing above this floor): everything else stands on it.
"""
