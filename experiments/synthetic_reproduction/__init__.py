"""The paper's comparisons on the synthetic corpus (run ``reproduce_synthetic`` with ``python -m``)."""
