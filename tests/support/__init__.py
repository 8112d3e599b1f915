"""Helpers only the tests and the benchmarks use (importable as `support`)."""
