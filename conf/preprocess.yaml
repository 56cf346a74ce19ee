# python -m nmb_lightning.preprocess raw_dir=<folder> out_dir=<cache>
defaults:
  - paths: default
  - _self_
  - override hydra/job_logging: disabled
  - override hydra/hydra_logging: disabled

# raw_dir: a Truebones-style folder (<root>/<Character>/*.bvh), one character's folder of BVHs,
# an AnyTop-processed folder (cond.npy + motions/), or "zoo" for the procedural creature zoo.
raw_dir: zoo
out_dir: ${paths.data_dir}/cache/${basename:${raw_dir}}
workers: 2
strict: false
subset: all            # all | bipeds | quadrupeds | flying | millipeds | snakes | fish | millipeds_snakes (+ _clean)
embedder: minilm       # minilm (all-MiniLM-L6-v2, 384-d, offline) | zeros
character: null        # name for a single-character folder (default: the folder name)
face_joints: null      # [r_hip, l_hip, r_shoulder, l_shoulder] joint names for an unseen skeleton
keep_bvh: true         # also write each canonical clip as BVH
overwrite: false       # rebuild a cache made with other settings
progress: true
zoo_seed: 0            # seed of the procedural zoo when raw_dir=zoo
debug: false           # show tracebacks

hydra:
  output_subdir: null
  run:
    dir: .
