hydra:
  run:
    dir: ${paths.log_dir}/evaluate/${now:%Y-%m-%d}/${now:%H-%M-%S}
  sweep:
    dir: /work/sweeprun/schedule_ablation_zoo
    subdir: ${hydra.job.num}
  launcher:
    _target_: hydra._internal.core_plugins.basic_launcher.BasicLauncher
  sweeper:
    _target_: hydra._internal.core_plugins.basic_sweeper.BasicSweeper
    max_batch_size: null
    params:
      +schedule: ease,linear,ease2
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
    - hydra.sweep.dir=/work/sweeprun/schedule_ablation_zoo
    - hydra.mode=MULTIRUN
    task:
    - sweep=schedule_ablation
    - ckpt_path=/work/sweeprun/feature_ablation_zoo/0/checkpoints/last.ckpt
    - steps=20
    - fid_ckpt=/work/sweeprun/fid_model/checkpoints/last.ckpt
  job:
    name: evaluate
    chdir: false
    override_dirname: ckpt_path=/work/sweeprun/feature_ablation_zoo/0/checkpoints/last.ckpt,fid_ckpt=/work/sweeprun/fid_model/checkpoints/last.ckpt,steps=20,sweep=schedule_ablation
    id: ???
    num: ???
    config_name: evaluate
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
    cwd: /work/sweep
    config_sources:
    - path: hydra.conf
      schema: pkg
      provider: hydra
    - path: /work/sweep/nmb_lightning/conf
      schema: file
      provider: main
    - path: /work/sweep/nmb_lightning/sweep_configs
      schema: file
      provider: nmb-sweeps
    - path: ''
      schema: structured
      provider: schema
    output_dir: ???
    choices:
      sweep: schedule_ablation
      paths: default
      hydra/env: default
      hydra/callbacks: null
      hydra/job_logging: default
      hydra/hydra_logging: default
      hydra/hydra_help: default
      hydra/help: default
      hydra/sweeper: basic
      hydra/launcher: basic
      hydra/output: default
  verbose: false
paths:
  data_dir: ${oc.env:NMB_DATA_DIR,${oc.env:HOME}/.cache/nmb_lightning}
  log_dir: ${oc.env:NMB_LOG_DIR,outputs}
  output_dir: ${hydra:runtime.output_dir}
ckpt_path: /work/sweeprun/feature_ablation_zoo/0/checkpoints/last.ckpt
anytop_ckpt: null
fid_ckpt: /work/sweeprun/fid_model/checkpoints/last.ckpt
cache_dir: null
settings:
- in_skel
methods:
- ours_ddim
- nla_euler
- nla_quaternion
- gt
pairs:
  dir: null
  category: walk_run
  n_per_skel: 5
  min_length: 40
  seed: 42
  limit: null
steps: 20
spacing: ddim
overlap: 30
schedule:
  kind: ease
  strength: 1.0
  value: 0.5
repetitions: 5
pool_cap: 30
seed: 0
reconstruction: hybrid
metric_source: export
probes: false
groundtruth: false
device: cpu
out_dir: ${hydra:runtime.output_dir}
debug_errors: false
rerun_done: false
threads: null
