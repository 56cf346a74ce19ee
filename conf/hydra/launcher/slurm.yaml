# One SLURM job per sweep job (hydra-submitit-launcher), one GPU task per rank: Lightning reads
# SLURM's environment, so DDP ranks are the tasks of that job and share its output directory.
#   python -m nmb_lightning.train -m sweep=feature_ablation hydra/launcher=slurm \
#       hydra.launcher.partition=gpu hydra.launcher.gpus_per_node=4 trainer=gpu trainer.devices=4
defaults:
  - submitit_slurm

partition: null            # your GPU partition
account: null
qos: null
nodes: 1
gpus_per_node: 1
tasks_per_node: ${.gpus_per_node}   # one task (DDP rank) per GPU
cpus_per_task: 8           # data loading workers + 1
mem_gb: 64
timeout_min: 2880
constraint: null           # e.g. a100
array_parallelism: 64      # jobs of the sweep running at once
setup: []                  # shell lines before the job, e.g. ["source ~/venvs/nmb/bin/activate"]
additional_parameters: {}  # any other sbatch option, e.g. {mail-user: me@lab.org}
submitit_folder: ${hydra.sweep.dir}/.submitit/%j
