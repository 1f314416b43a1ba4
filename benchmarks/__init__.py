"""Benchmarks: scripts that print what they measure (run as ``python -m benchmarks.NAME``)."""
