# @package _global_
# The paper's input-feature ablation, CPU-sized on the procedural zoo, in both readings: a
# feature group removed from the encoder's input (w/o Rot, w/o Vel) and only that group kept (the
# released code's modes: Rot only, Vel only), beside Full; a small model (H=32, L=2), 2000 steps,
# 2 seeds. Each job then runs the in-skeleton protocol on the walk->run pairs (the paper's
# ablation benchmark) with 20 DDIM steps, with the NLA crossfades and the ground-truth windows
# as reference rows. For FIDs comparable across rows, name one fixed FID encoder (the committed
# report uses the main job's model, `python -m nmb_lightning.train`); each job's own-encoder FID
# is kept beside it:
#   python -m nmb_lightning.train -m sweep=feature_ablation_zoo evaluate.fid_ckpt=<model.ckpt>
#   python -m nmb_lightning.report <multirun dir> --name feature_ablation_zoo
# About 80 minutes on a 2-core CPU (10 jobs, two at a time, one thread each).
defaults:
  - override /hydra/launcher: joblib

validate_first: true
threads: 1
data:
  batch_size: 8
  bucket: true
model:
  net:
    d: 32
    layers: 2
    heads: 4
    ffn: 128
  optimizer:
    lr: 1.0e-3
  scheduler:
    step_size: 500
    gamma: 0.7
trainer:
  max_steps: 2000
  val_check_interval: 200
  limit_val_batches: 4
  log_every_n_steps: 20
callbacks:
  model_checkpoint:
    every_n_train_steps: 1000
evaluate:
  settings: [in_skel]
  methods: [ours_ddim, nla_euler, nla_quaternion, gt]
  steps: 20
  pairs: {category: walk_run}
  probes: true
  groundtruth: false
  fid_ckpt: null           # one fixed FID encoder for every row (see the command above)

hydra:
  launcher:
    n_jobs: 2
  sweeper:
    params:
      +ablation: none,wo_rot,wo_vel,only_rot,only_vel
      seed: 1,2
