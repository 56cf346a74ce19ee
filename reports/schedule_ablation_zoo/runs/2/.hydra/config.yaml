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
  strength: 2.0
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
