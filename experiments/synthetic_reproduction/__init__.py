"""The paper's comparisons on the synthetic corpus (``python -m experiments.synthetic_reproduction.reproduce_synthetic``)."""
