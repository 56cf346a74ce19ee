# @package _global_
# Optuna over the paper-size model on Truebones, for a GPU cluster; objective: the in-skeleton FID
# of the evaluation protocol after training (pruning on val/loss while training).
#   python -m nmb_lightning.train -m hparams_search=nmb_paper hydra/launcher=slurm \
#       hydra.sweeper.storage=postgresql://user:pw@db-host/nmb
defaults:
  - override /experiment: paper
  - override /hydra/sweeper: optuna

trainer:
  max_steps: 100000
  val_check_interval: 5000
evaluate:
  settings: [in_skel]
  methods: [ours_ddim]
  pairs: {category: walk_run}
  probes: false

hydra:
  sweep:
    dir: ${paths.log_dir}/optuna/${hydra.sweeper.study_name}
  sweeper:
    study_name: nmb_paper
    objective: eval/in_skel/ours_ddim/fid
    n_trials: 40
    n_jobs: 8
    pruner:
      n_startup_trials: 5
      n_warmup_steps: 20000
    params:
      model.optimizer.lr: tag(log, interval(3e-5, 1e-3))
      model.net.d: choice(128, 256)
      model.net.layers: choice(2, 4, 6)
      model.net.modulation: choice(inside, after)
      model.lambda_rot: interval(0.25, 2.0)
