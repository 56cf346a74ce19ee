hydra:
  run:
    dir: ${paths.log_dir}/evaluate/${now:%Y-%m-%d}/${now:%H-%M-%S}
  sweep:
    dir: local/sweeps/from_crossfade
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
    _target_: hydra._internal.core_plugins.basic_sweeper.BasicSweeper
    max_batch_size: null
    params: null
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
    - hydra/launcher=joblib
    - hydra.launcher.n_jobs=2
    - hydra.sweep.dir=local/sweeps/from_crossfade
    - hydra.mode=MULTIRUN
    task:
    - ckpt_path=pretrained:zoo
    - fid_ckpt=local/runs/mainjob/checkpoints/last.ckpt
    - settings=[in_skel]
    - methods=[ours_ddim,nla_euler,gt]
    - pairs.category=walk_run
    - groundtruth=true
    - probes=false
    - keep_input=true
    - steps=20
    - threads=1
    - from_crossfade=0.0,0.15,0.3,0.5
  job:
    name: evaluate
    chdir: false
    override_dirname: ckpt_path=pretrained:zoo,fid_ckpt=local/runs/mainjob/checkpoints/last.ckpt,from_crossfade=0.0,0.15,0.3,0.5,groundtruth=true,keep_input=true,methods=[ours_ddim,nla_euler,gt],pairs.category=walk_run,probes=false,settings=[in_skel],steps=20,threads=1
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
      sweep: null
      paths: default
      hydra/env: default
      hydra/callbacks: null
      hydra/job_logging: default
      hydra/hydra_logging: default
      hydra/hydra_help: default
      hydra/help: default
      hydra/sweeper: basic
      hydra/launcher: joblib
      hydra/output: default
  verbose: false
paths:
  data_dir: ${oc.env:NMB_DATA_DIR,${oc.env:HOME}/.cache/nmb_lightning}
  log_dir: ${oc.env:NMB_LOG_DIR,outputs}
  output_dir: ${hydra:runtime.output_dir}
ckpt_path: pretrained:zoo
anytop_ckpt: null
fid_ckpt: local/runs/mainjob/checkpoints/last.ckpt
cache_dir: null
settings:
- in_skel
methods:
- ours_ddim
- nla_euler
- gt
pairs:
  dir: null
  category: walk_run
  n_per_skel: 5
  min_length: 40
  seed: 42
  limit: null
steps: 20
invert_from: 0
keep_input: true
feather: 0
from_crossfade: 0.0
noise_scale: 1.0
spacing: ddim
overlap: 30
schedule:
  kind: ease
  strength: 1.0
  value: 0.5
repetitions: 5
batch_size: auto
reuse_inversions: true
pool_cap: 30
seed: 0
reconstruction: hybrid
m2m:
  examples: motion
  channels: rotations
  root: false
metric_source: export
probes: false
groundtruth: true
fid_study: false
device: cpu
out_dir: ${hydra:runtime.output_dir}
debug_errors: false
rerun_done: false
threads: 1
