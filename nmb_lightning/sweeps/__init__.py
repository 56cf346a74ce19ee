"""Sweep machinery: multirun job records, Lightning DDP inside Hydra multirun, the Optuna study
driver behind ``hydra/sweeper=optuna``. The sweeps themselves are configs in the repository's
``sweeps/`` folder."""
