# python -m nmb_lightning.blend ckpt_path=<run>/checkpoints/last.ckpt ref=<clip> tgt=<clip> [...]
# A clip is a BVH file, a cached clip (Character/stem), or (retargeting reference) a character.
defaults:
  - paths: default
  - _self_

ckpt_path: ???
ref: ???
tgt: ???
cache_dir: null          # the dataset cache for cached clips (null: the training cache, if it is
                         # still there); BVH files need only the checkpoint
ref_range: null          # [start, stop) feature frames of the reference (null: all)
tgt_range: null          # same for the target
overlap: 30              # transition frames
schedule:                # +schedule=linear|ease|ease2|constant, or schedule.kind=...
  kind: ease
  strength: 1.0
  value: 0.5
mode: auto               # auto (in_skel when one skeleton, else cross) | in_skel | cross | retarget
sampler: null            # null: ddim for blends, ddpm for retargeting | ddim | ddpm
inversion: true          # DDIM-invert the inputs for the starting noise (spec E.2, E.5)
steps: 100               # diffusion steps; fewer = respaced DDIM (faster, see README)
invert_from: 0           # DDIM inversion starts at this chain index (0: the released code; k >= 1
                         # starts from sqrt(abar_k) x0, skipping the t=0 call)
keep_input: true         # inpaint: the pure zones are the input's own frames at every step, so
                         # only the transition is generated and your frames come back unchanged
                         # (false: the released code, which regenerates them; see
                         # reports/pretrained/README.md for what each measures)
feather: 0               # with keep_input: the inputs also guide the transition's first and last
                         # N frames (weight falling from each seam) at every step but the last
from_crossfade: 0.3      # with keep_input, in-skeleton: the transition starts from the inputs'
                         # crossfade at the noise level of the last share f of the steps, and
                         # only those run (SDEdit on the crossfade); 0: generated from noise,
                         # the released code (see reports/pretrained/README.md)
noise_scale: 0.15        # std of a blend's fresh starting noise where none is inverted (a cross
                         # blend's target side): 1 = the paper's N(0, I); 0.15 measured smoother
                         # cross blends (reports/pretrained/README.md); retargeting: unchanged
spacing: ddim            # respacing of fewer steps: ddim (every k-th step, the reference) | even
seed: 0
repetitions: 1           # stochastic blends (cross, ddpm): one output per repetition
reconstruction: hybrid   # hybrid | positions_ik | rotations (see README for their errors)
refine_steps: 0          # extra Adam IK steps after the one-pass solve
space: canonical         # canonical | original (the source files' scale and orientation)
face_joints: null        # unseen skeleton: [r_hip, l_hip, r_shoulder, l_shoulder] joint names
out_dir: ${hydra:runtime.output_dir}
gif: true
mp4: false               # also an MP4 when ffmpeg is on PATH
device: cpu
progress: false          # print "progress <stage> <k>/<n>" after each denoising call
debug_errors: false

hydra:
  run:
    dir: ${paths.log_dir}/blend/${now:%Y-%m-%d}/${now:%H-%M-%S}
  job:
    chdir: false
