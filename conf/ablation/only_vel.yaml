# @package _global_
# Feature ablation, the released code's reading: +ablation=only_vel (the encoder sees only the
# velocities (slots 9:12); semantic_feat_mode=vel)
model:
  net:
    ablation: only_vel
