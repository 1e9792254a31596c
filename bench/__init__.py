"""Benchmarks of auvpolar against what users would use instead: `make bench` (bench/run.py)."""
