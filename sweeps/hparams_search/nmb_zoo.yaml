# @package _global_
# Optuna (TPE + median pruning) over the NMB training settings on the procedural zoo, CPU-sized.
#   python -m nmb_lightning.train -m hparams_search=nmb_zoo
# Re-running the same command continues the study (same storage, same study name).
defaults:
  - override /hydra/sweeper: optuna

validate_first: false
trainer:
  max_steps: 1000
  val_check_interval: 100
  limit_val_batches: 4

hydra:
  sweep:
    dir: ${paths.log_dir}/optuna/${hydra.sweeper.study_name}
  sweeper:
    study_name: nmb_zoo
    objective: val/loss
    n_trials: 20
    n_jobs: 1
    pruner:
      n_startup_trials: 3
      n_warmup_steps: 200
    params:
      model.optimizer.lr: tag(log, interval(1e-4, 3e-3))
      model.net.d: choice(32, 64)
      model.net.layers: choice(1, 2, 3)
      model.net.modulation: choice(inside, after)
      model.lambda_rot: interval(0.25, 2.0)
