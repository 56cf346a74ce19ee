# python -m nmb_lightning.train [group=option ...] [key=value ...]
defaults:
  - _self_               # first: the groups below (experiment, debug) override these keys
  - paths: default
  - data: zoo
  - model: nmb
  - trainer: cpu
  - logger: csv
  - callbacks: default
  - experiment: quickstart
  - debug: null
  - sweep: null          # a named sweep of sweeps/sweep/ (with -m): sweep=feature_ablation_zoo
  - hparams_search: null # an Optuna study of sweeps/hparams_search/: hparams_search=nmb_zoo

task_name: train
seed: 42
ckpt_path: null        # resume: a checkpoint path (e.g. <run>/checkpoints/last.ckpt)
init_from: null        # fine-tune: start from these weights (a checkpoint or pretrained:<name>)
                       # with a fresh optimiser and schedule; its network config must match
deterministic: false   # torch deterministic algorithms (CPU runs then repeat exactly)
debug_errors: false    # show tracebacks for user errors
validate_first: false  # one validation before training (a baseline for the loss curve)
evaluate: null         # after training, the evaluation protocol: {} for conf/evaluate.yaml's
                       # defaults, or options, e.g. evaluate={steps:20,settings:[in_skel]}
rerun_done: false      # multirun: train jobs again that a previous run of the sweep finished
threads: null          # torch CPU threads of this job (parallel jobs: 1 each); null: torch's default

hydra:
  run:
    dir: ${paths.log_dir}/${task_name}/${now:%Y-%m-%d}/${now:%H-%M-%S}
  sweep:
    dir: ${paths.log_dir}/multirun/${now:%Y-%m-%d}/${now:%H-%M-%S}
    subdir: ${hydra.job.num}
  job:
    chdir: false
