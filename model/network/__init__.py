"""The network and its configs: the transformer, attention, tactile pathway and its variants,
codec, text encoder, backbone loading, parameterisation and the model-input builder (used by
training and inference alike). Imports nothing from the rest of dtwm_model."""
