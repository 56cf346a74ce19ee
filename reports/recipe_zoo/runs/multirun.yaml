hydra:
  run:
    dir: ${paths.log_dir}/${task_name}/${now:%Y-%m-%d}/${now:%H-%M-%S}
  sweep:
    dir: ${paths.log_dir}/optuna/${hydra.sweeper.study_name}
    subdir: ${hydra.job.num}
  launcher:
    _target_: hydra_plugins.hydra_joblib_launcher.joblib_launcher.JoblibLauncher
    n_jobs: 2
    backend: null
    prefer: processes
    require: null
    verbose: 0
    timeout: null
    pre_dispatch: 2*n_jobs
    batch_size: auto
    temp_folder: null
    max_nbytes: null
    mmap_mode: r
  sweeper:
    _target_: hydra_plugins.nmb_sweeps.optuna_sweeper.OptunaSweeper
    _recursive_: false
    study_name: recipe_zoo
    storage: sqlite:///${hydra.sweep.dir}/optuna.db
    direction: minimize
    objective: eval/in_skel/ours_ddim/jerk_ratio
    prune_on: val/loss
    n_trials: 8
    n_jobs: 2
    sampler:
      _target_: optuna.samplers.TPESampler
      seed: 0
    pruner:
      _target_: optuna.pruners.MedianPruner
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
    enqueue:
    - model.scheduler.kind: step
      model.optimizer.lr: 0.0005
      callbacks: default
      model.net.dropout: 0.1
      model.lambda_rot: 1.0
      model.net.d: 64
      data.batch_size: 8
    - model.scheduler.kind: cosine
      model.optimizer.lr: 0.001
      callbacks: default
      model.net.dropout: 0.1
      model.lambda_rot: 1.0
      model.net.d: 64
      data.batch_size: 8
    - model.scheduler.kind: step
      model.optimizer.lr: 0.0005
      callbacks: ema
      model.net.dropout: 0.1
      model.lambda_rot: 1.0
      model.net.d: 64
      data.batch_size: 8
    - model.scheduler.kind: step
      model.optimizer.lr: 0.0005
      callbacks: default
      model.net.dropout: 0.0
      model.lambda_rot: 1.0
      model.net.d: 64
      data.batch_size: 8
    - model.scheduler.kind: step
      model.optimizer.lr: 0.0005
      callbacks: default
      model.net.dropout: 0.1
      model.lambda_rot: 2.0
      model.net.d: 64
      data.batch_size: 8
    - model.scheduler.kind: step
      model.optimizer.lr: 0.0005
      callbacks: default
      model.net.dropout: 0.1
      model.lambda_rot: 1.0
      model.net.d: 96
      data.batch_size: 8
    - model.scheduler.kind: step
      model.optimizer.lr: 0.0005
      callbacks: default
      model.net.dropout: 0.1
      model.lambda_rot: 1.0
      model.net.d: 64
      data.batch_size: 16
    - model.scheduler.kind: cosine
      model.optimizer.lr: 0.001
      callbacks: ema
      model.net.dropout: 0.0
      model.lambda_rot: 1.0
      model.net.d: 64
      data.batch_size: 8
  help:
    app_name: ${hydra.job.name}
    header: '${hydra.help.app_name} is powered by Hydra.

      '
    footer: 'Powered by Hydra (https://hydra.cc)

      Use --hydra-help to view Hydra specific help

      '
    template: '${hydra.help.header}

      == Configuration groups ==

      Compose your configuration from those groups (group=option)


      $APP_CONFIG_GROUPS


      == Config ==

      Override anything in the config (foo.bar=value)


      $CONFIG


      ${hydra.help.footer}

      '
  hydra_help:
    template: 'Hydra (${hydra.runtime.version})

      See https://hydra.cc for more info.


      == Flags ==

      $FLAGS_HELP


      == Configuration groups ==

      Compose your configuration from those groups (For example, append hydra/job_logging=disabled
      to command line)


      $HYDRA_CONFIG_GROUPS


      Use ''--cfg hydra'' to Show the Hydra config.

      '
    hydra_help: ???
  hydra_logging:
    version: 1
    formatters:
      simple:
        format: '[%(asctime)s][HYDRA] %(message)s'
    handlers:
      console:
        class: logging.StreamHandler
        formatter: simple
        stream: ext://sys.stdout
    root:
      level: INFO
      handlers:
      - console
    loggers:
      logging_example:
        level: DEBUG
    disable_existing_loggers: false
  job_logging:
    version: 1
    formatters:
      simple:
        format: '[%(asctime)s][%(name)s][%(levelname)s] - %(message)s'
    handlers:
      console:
        class: logging.StreamHandler
        formatter: simple
        stream: ext://sys.stdout
      file:
        class: logging.FileHandler
        formatter: simple
        filename: ${hydra.runtime.output_dir}/${hydra.job.name}.log
    root:
      level: INFO
      handlers:
      - console
      - file
    disable_existing_loggers: false
  env: {}
  mode: MULTIRUN
  searchpath: []
  callbacks: {}
  output_subdir: .hydra
  overrides:
    hydra:
    - hydra.mode=MULTIRUN
    task:
    - hparams_search=recipe_zoo
  job:
    name: train
    chdir: false
    override_dirname: hparams_search=recipe_zoo
    id: ???
    num: ???
    config_name: train
    env_set: {}
    env_copy: []
    config:
      override_dirname:
        kv_sep: '='
        item_sep: ','
        exclude_keys: []
  runtime:
    version: 1.3.8
    version_base: '1.3'
    cwd: /work/main
    config_sources:
    - path: hydra.conf
      schema: pkg
      provider: hydra
    - path: /work/main/nmb_lightning/conf
      schema: file
      provider: main
    - path: /work/main/nmb_lightning/sweep_configs
      schema: file
      provider: nmb-sweeps
    - path: ''
      schema: structured
      provider: schema
    output_dir: ???
    choices:
      hparams_search: recipe_zoo
      sweep: null
      debug: null
      experiment: quickstart
      callbacks: default
      logger: csv
      trainer: cpu
      model: nmb
      data: zoo
      paths: default
      hydra/env: default
      hydra/callbacks: null
      hydra/job_logging: default
      hydra/hydra_logging: default
      hydra/hydra_help: default
      hydra/help: default
      hydra/sweeper: optuna
      hydra/launcher: joblib
      hydra/output: default
  verbose: false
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
