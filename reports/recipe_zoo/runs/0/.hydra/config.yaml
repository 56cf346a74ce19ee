task_name: train
seed: 42
ckpt_path: null
deterministic: false
debug_errors: false
validate_first: false
evaluate:
  settings:
  - in_skel
  methods:
  - ours_ddim
  - nla_euler
  - gt
  steps: 20
  pairs:
    category: walk_run
  probes: false
  groundtruth: true
rerun_done: false
threads: 1
paths:
  data_dir: ${oc.env:NMB_DATA_DIR,${oc.env:HOME}/.cache/nmb_lightning}
  log_dir: ${oc.env:NMB_LOG_DIR,outputs}
  output_dir: ${hydra:runtime.output_dir}
data:
  _target_: nmb_lightning.data.datamodule.MotionDataModule
  raw_dir: zoo
  cache_dir: null
  data_dir: ${paths.data_dir}
  zoo_seed: 0
  subset: all
  embedder: minilm
  batch_size: 8
  crop: 40
  min_frames: 20
  val_fraction: 0.1
  seed: ${seed}
  num_workers: 0
  balanced: true
  augment: 0.0
  bucket: true
  temporal_window: 31
  tpose_row: self
  max_joints: 143
  epoch_size: null
  preprocess_workers: 2
model:
  _target_: nmb_lightning.lit.NMBLitModule
  net:
    _target_: nmb_lightning.model.build_model
    name_dim: ???
    kind: nmb
    d: 64
    layers: 2
    heads: 4
    ffn: 256
    dropout: 0.1
    modulation: inside
    head_depth: 2
    pool: mean
    virtual_joints: 5
    encoder_positions: crop
    ablation: none
    ablation_target: encoder
    bias_form: key_i
    shared_tables: null
    checkpointing: false
  optimizer:
    _target_: torch.optim.AdamW
    _partial_: true
    lr: 0.0005
    weight_decay: 0.0
  scheduler:
    _target_: nmb_lightning.lit.schedules.lr_schedule
    _partial_: true
    kind: step
    step_size: 200
    gamma: 0.8
    warmup_steps: 50
    total_steps: ${trainer.max_steps}
    min_lr_ratio: 0.0
  diffusion_steps: 100
  lambda_rot: 1.0
  nan_policy: skip
  compile: false
trainer:
  _target_: lightning.pytorch.Trainer
  max_steps: 700
  max_epochs: -1
  val_check_interval: 100
  check_val_every_n_epoch: null
  limit_val_batches: 4
  log_every_n_steps: 20
  gradient_clip_val: null
  deterministic: ${deterministic}
  use_distributed_sampler: false
  num_sanity_val_steps: 0
  enable_progress_bar: true
  default_root_dir: ${paths.output_dir}
  accelerator: cpu
  strategy: auto
  devices: 1
  num_nodes: 1
  precision: null
  fast_dev_run: false
  min_epochs: null
  min_steps: null
  max_time: null
  limit_train_batches: null
  limit_test_batches: null
  limit_predict_batches: null
  overfit_batches: 0.0
  enable_checkpointing: null
  enable_model_summary: null
  accumulate_grad_batches: 1
  gradient_clip_algorithm: null
  benchmark: null
  inference_mode: true
  profiler: null
  detect_anomaly: false
  barebones: false
  sync_batchnorm: false
  reload_dataloaders_every_n_epochs: 0
  enable_autolog_hparams: true
  model_registry: null
logger:
  csv:
    _target_: lightning.pytorch.loggers.CSVLogger
    save_dir: ${paths.output_dir}
    name: csv
    version: ''
callbacks:
  model_checkpoint:
    _target_: lightning.pytorch.callbacks.ModelCheckpoint
    dirpath: ${paths.output_dir}/checkpoints
    filename: step{step:07d}
    auto_insert_metric_name: false
    every_n_train_steps: 700
    save_top_k: -1
    save_last: true
optuna_trial: 1
