# Optuna study over training jobs (nmb_lightning.sweeps.optuna): the ask/tell loop of optuna 5.
# Pick a search with hparams_search=<name> (sweeps/hparams_search/); every field can be overridden,
# e.g. hydra.sweeper.n_trials=50 hydra.sweeper.storage=postgresql://user:pw@host/db
_target_: hydra_plugins.nmb_sweeps.optuna_sweeper.OptunaSweeper
_recursive_: false         # sampler/pruner stay configs: a resumed study reseeds its sampler
study_name: nmb
storage: sqlite:///${hydra.sweep.dir}/optuna.db  # many machines: a PostgreSQL URL
direction: minimize        # minimize | maximize
objective: val/loss        # a key of the job's metrics (val/loss, eval/in_skel/ours_ddim/fid, ...)
prune_on: val/loss         # the intermediate value each validation reports for pruning
n_trials: 20               # total finished (complete + pruned) trials; a re-run tops the study up
n_jobs: 1                  # trials asked at once and handed to the launcher together
sampler:
  _target_: optuna.samplers.TPESampler
  seed: 0
pruner:
  _target_: optuna.pruners.MedianPruner
  n_startup_trials: 3
  n_warmup_steps: 0
params: {}                 # name: hydra sweep syntax, e.g. tag(log, interval(1e-5, 1e-3))
enqueue: []                # parameter sets to try first (known good settings)
max_failures: 4            # this many failed trials in a row stop the study (0: never)
