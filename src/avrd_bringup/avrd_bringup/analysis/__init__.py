"""Analyses run from the command line: Table IV-1 (measurement_errors), filter consistency (filter_check),
seeded batches (batch). Monte Carlo harnesses over the pure cores or the graph; none is on a run's path."""
