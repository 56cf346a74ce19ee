# python -m nmb_lightning.evaluate ckpt_path=<NMB checkpoint> [anytop_ckpt=<AnyTop checkpoint>]
defaults:
  - paths: default
  - _self_
  - sweep: null          # a named sweep of sweeps/sweep/ (with -m): sweep=schedule_ablation

ckpt_path: ???
anytop_ckpt: null        # the AnyTop baseline (train it with model=anytop); null: skipped
fid_ckpt: null           # the NMB checkpoint whose encoder defines FID (null: ckpt_path's, as
                         # the paper); one fixed encoder makes FIDs of different models comparable
cache_dir: null          # null: the checkpoint's training cache
settings: [in_skel, cross, retarget]
methods: null            # null: every method of each setting (ours, baselines); or a list
pairs:
  dir: null              # a folder with in_skel/ and x_skel/ ref.txt + tgt.txt (null: generate)
  category: all_all      # A_B, each all|walk|run|idle|attack|die|other (spec F.1)
  n_per_skel: 5
  min_length: 40
  seed: 42
  limit: null            # at most this many pairs per setting (quick runs)
steps: 100
invert_from: 0           # DDIM inversion starts at this chain index (0: the released code; k >= 1
                         # starts from sqrt(abar_k) x0, skipping the t=0 call)
keep_input: false        # inpaint: the pure zones are the input's own frames at every step, so
                         # only the transition is generated (false: the released code and the
                         # paper's protocol; blend's default is true: pass it to measure that)
feather: 0               # with keep_input: the inputs also guide the transition's first and last
                         # N frames (weight falling from each seam) at every step but the last
from_crossfade: 0.0      # with keep_input, in-skeleton: the transition starts from the inputs'
                         # crossfade at the noise level of the last share f of the steps, and
                         # only those run (SDEdit on the crossfade); 0: generated from noise,
                         # the released code; blend: 0.3
noise_scale: 1.0         # std of a blend's fresh starting noise where none is inverted (a cross
                         # blend's target side): 1 = the paper's N(0, I) and protocol; blend: 0.15
spacing: ddim            # respacing of fewer steps: ddim (every k-th, the reference) | even
overlap: 30
schedule:                # +schedule=linear|ease|ease2|constant
  kind: ease
  strength: 1.0
  value: 0.5
repetitions: 5           # samples per pair for the stochastic settings
batch_size: auto         # pairs per denoising call, one skeleton per batch; auto: 1 on CPU (where
                         # batching measured slower), 8 on GPU; same metrics either way
reuse_inversions: true   # DDIM-invert each clip once for all its pairs and settings (exact:
                         # inversion is deterministic); false: every pair inverts its own clips
pool_cap: 30
seed: 0
reconstruction: hybrid
m2m:                     # how the m2m baseline runs (defaults: as the released code)
  examples: motion       # motion (the target's clips of the source's action, as the paper's
                         # walking Table C) | all | others (no clip of that action)
  channels: rotations    # what the source sets: rotations (+ the root's trajectory when the
                         # root is paired) | all (every channel of a paired joint)
  root: false            # the derived correspondence pairs the roots too
metric_source: export    # export: positions of the written BVH (spec F.2) | features: before export
probes: true             # k-NN latent probes (group, action) and a t-SNE picture
groundtruth: true        # on the zoo: errors against its exact retargeting/blending references
fid_study: false         # in_skel: FID of real frames and of each method split into its terms
                         # (evaluation/fid_study.py; on the zoo also its exact transitions)
device: cpu
out_dir: ${hydra:runtime.output_dir}
debug_errors: false
rerun_done: false        # multirun: evaluate again jobs that a previous run of the sweep finished
threads: null            # torch CPU threads (parallel jobs: 1 each)

hydra:
  run:
    dir: ${paths.log_dir}/evaluate/${now:%Y-%m-%d}/${now:%H-%M-%S}
  sweep:
    dir: ${paths.log_dir}/multirun/${now:%Y-%m-%d}/${now:%H-%M-%S}
    subdir: ${hydra.job.num}
  job:
    chdir: false
