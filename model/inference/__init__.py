"""Inference: the predictor, the sampler, the motion composition and prediction files."""
