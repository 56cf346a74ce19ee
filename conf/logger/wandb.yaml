# Offline by default, no account needed; `wandb sync <run>/wandb/offline-run-*` uploads later.
defaults:
  - csv
wandb:
  _target_: lightning.pytorch.loggers.WandbLogger
  save_dir: ${paths.output_dir}
  project: nmb-lightning
  name: ${task_name}
  offline: true           # logger.wandb.offline=false to stream to a wandb account
  log_model: false
