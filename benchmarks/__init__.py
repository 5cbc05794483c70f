"""Benchmark scripts; run them all with ``python benchmarks/run_all.py``."""
