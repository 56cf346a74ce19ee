# @package _global_
# Feature ablation, the released code's reading: +ablation=only_rot (the encoder sees only the
# 6D rotations (slots 3:9); semantic_feat_mode=rots)
model:
  net:
    ablation: only_rot
