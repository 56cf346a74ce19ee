"""Hydra plugins of nmb-lightning: the ``sweeps/`` search path and the Optuna sweeper."""
