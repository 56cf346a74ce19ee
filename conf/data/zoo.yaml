# The procedural creature zoo (generated on first use, then preprocessed like real BVH).
_target_: nmb_lightning.data.datamodule.MotionDataModule
raw_dir: zoo
cache_dir: null          # default: ${paths.data_dir}/cache/<raw folder name>
data_dir: ${paths.data_dir}
zoo_seed: 0
subset: all
embedder: minilm         # minilm | zeros
batch_size: 10
crop: 40
min_frames: 20
val_fraction: 0.1
seed: ${seed}
num_workers: 0
balanced: true
augment: 0.0             # probability of a joint add/remove augmentation per item (spec D.5)
bucket: false            # batch similar joint counts together
temporal_window: 31
tpose_row: self          # self (NMB) | window (AnyTop)
max_joints: 143
epoch_size: null         # samples per epoch (null: one per clip, as the reference)
preprocess_workers: 2
