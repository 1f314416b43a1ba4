"""Training: the trainer, distillation, the held-out check, motion training, the training-run
assembly (``build``) and the recipe of the bundled default (``train_default``)."""
