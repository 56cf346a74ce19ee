paths:
  data_dir: ${oc.env:NMB_DATA_DIR,${oc.env:HOME}/.cache/nmb_lightning}
  log_dir: ${oc.env:NMB_LOG_DIR,outputs}
  output_dir: ${hydra:runtime.output_dir}
ckpt_path: /work/main/local/runs/zoo_smooth/checkpoints/step0005000.ckpt
anytop_ckpt: null
fid_ckpt: /work/main/local/runs/mainjob/checkpoints/last.ckpt
cache_dir: null
settings:
- cross
methods:
- ours_ddim
pairs:
  dir: null
  category: walk_run
  n_per_skel: 1
  min_length: 40
  seed: 42
  limit: null
steps: 20
invert_from: 0
keep_input: true
spacing: ddim
overlap: 30
schedule:
  kind: ease
  strength: 1.0
  value: 0.5
repetitions: 3
batch_size: auto
reuse_inversions: true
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
threads: 1
