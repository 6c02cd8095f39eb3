"""The harness floor: suites, cells, schedulers, records, best-known values, verification,
external solutions, the model collection and the report.

Imports every floor below it (runners, models, algorithms, instances, ground).
"""
