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
from_crossfade: 0.3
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
