# @package _global_
# The CPU recipe search (issue: blends that look like motion): Optuna over the training settings
# of the zoo's small model with a *blend* metric as the objective: the mean Jerk ratio of the
# in-skeleton walk->run blends (19 pairs, 20 DDIM steps; the ground-truth windows score ~3.3),
# with FID, Proximity and the zoo's ground-truth blend/retarget errors recorded beside it.
# First the one-factor-at-a-time screen of `enqueue` (the quickstart recipe and one change at a
# time), then TPE trials; median pruning on val/loss. Two trials at a time, one thread each.
#   python -m nmb_lightning.train -m hparams_search=recipe_zoo
#   python -m nmb_lightning.report <sweep dir> --name recipe_zoo
defaults:
  - override /hydra/sweeper: optuna
  - override /hydra/launcher: joblib

validate_first: false
threads: 1
trainer:
  max_steps: 700
  val_check_interval: 100
  limit_val_batches: 4
  log_every_n_steps: 20
callbacks:
  model_checkpoint:
    every_n_train_steps: 700
model:
  scheduler:
    warmup_steps: 50           # used by kind=cosine
evaluate:
  settings: [in_skel]
  methods: [ours_ddim, nla_euler, gt]
  steps: 20
  pairs: {category: walk_run}
  probes: false
  groundtruth: true

hydra:
  launcher:
    n_jobs: 2
  sweep:
    dir: ${paths.log_dir}/optuna/${hydra.sweeper.study_name}
  sweeper:
    study_name: recipe_zoo
    objective: eval/in_skel/ours_ddim/jerk_ratio
    n_trials: 8
    n_jobs: 2
    pruner:
      n_startup_trials: 4
      n_warmup_steps: 300
    params:
      model.scheduler.kind: choice(step, cosine)
      model.optimizer.lr: choice(5.0e-4, 1.0e-3)
      callbacks: choice(default, ema)
      model.net.dropout: choice(0.0, 0.1)
      model.lambda_rot: choice(0.5, 1.0, 2.0)
      model.net.d: choice(64, 96)
      data.batch_size: choice(8, 16)
    enqueue:                   # the quickstart recipe, then one change each
      - {model.scheduler.kind: step, model.optimizer.lr: 5.0e-4, callbacks: default, model.net.dropout: 0.1, model.lambda_rot: 1.0, model.net.d: 64, data.batch_size: 8}
      - {model.scheduler.kind: cosine, model.optimizer.lr: 1.0e-3, callbacks: default, model.net.dropout: 0.1, model.lambda_rot: 1.0, model.net.d: 64, data.batch_size: 8}
      - {model.scheduler.kind: step, model.optimizer.lr: 5.0e-4, callbacks: ema, model.net.dropout: 0.1, model.lambda_rot: 1.0, model.net.d: 64, data.batch_size: 8}
      - {model.scheduler.kind: step, model.optimizer.lr: 5.0e-4, callbacks: default, model.net.dropout: 0.0, model.lambda_rot: 1.0, model.net.d: 64, data.batch_size: 8}
      - {model.scheduler.kind: step, model.optimizer.lr: 5.0e-4, callbacks: default, model.net.dropout: 0.1, model.lambda_rot: 2.0, model.net.d: 64, data.batch_size: 8}
      - {model.scheduler.kind: step, model.optimizer.lr: 5.0e-4, callbacks: default, model.net.dropout: 0.1, model.lambda_rot: 1.0, model.net.d: 96, data.batch_size: 8}
      - {model.scheduler.kind: step, model.optimizer.lr: 5.0e-4, callbacks: default, model.net.dropout: 0.1, model.lambda_rot: 1.0, model.net.d: 64, data.batch_size: 16}
      - {model.scheduler.kind: cosine, model.optimizer.lr: 1.0e-3, callbacks: ema, model.net.dropout: 0.0, model.lambda_rot: 1.0, model.net.d: 64, data.batch_size: 8}
