# @package _global_
# The paper's input-feature ablation at paper scale (Truebones, H=128, L=4, 500k steps, 3 seeds),
# for a GPU cluster; each job evaluates the in-skeleton walk->run benchmark with 100 DDIM steps.
#   python -m nmb_lightning.train -m sweep=feature_ablation hydra/launcher=slurm \
#       hydra.launcher.partition=<gpu partition> data.raw_dir=/data/Truebones_Zoo \
#       evaluate.fid_ckpt=<one fixed NMB checkpoint, for FIDs comparable across rows>
# Both readings of the ablation (remove a group: w/o Rot/Vel; keep only it: Rot/Vel only), with
# the NLA crossfades and the ground-truth windows as reference rows.
defaults:
  - override /experiment: paper

evaluate:
  settings: [in_skel]
  methods: [ours_ddim, nla_euler, nla_quaternion, gt]
  steps: 100
  pairs: {category: walk_run}
  probes: true
  fid_ckpt: null           # one fixed FID encoder for every row (see the command above)

hydra:
  sweeper:
    params:
      +ablation: none,wo_rot,wo_vel,only_rot,only_vel
      seed: 1,2,3
