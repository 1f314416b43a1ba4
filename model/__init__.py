"""dtwm_model: the Dexterous Tactile World Model on the Wan2.2 backbone (pure torch)."""
