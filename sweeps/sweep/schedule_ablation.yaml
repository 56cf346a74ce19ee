# @package _global_
# The paper's blending-schedule ablation (Ease 1.0 / Linear / Ease 2.0): no retraining, one
# evaluation per schedule of the given checkpoint(s) on the in-skeleton walk->run benchmark.
# Several checkpoints (e.g. the seeds of a training sweep) are averaged by the report.
#   python -m nmb_lightning.evaluate -m sweep=schedule_ablation ckpt_path=A.ckpt,B.ckpt
# Zoo/CPU scale: add steps=20. The NLA crossfades (same schedule) and the ground-truth windows
# are reference rows; fid_ckpt=<one checkpoint> puts every job's FID in one encoder's space.
settings: [in_skel]
methods: [ours_ddim, nla_euler, nla_quaternion, gt]
pairs: {category: walk_run}
probes: false
groundtruth: false

hydra:
  sweeper:
    params:
      +schedule: ease,linear,ease2
