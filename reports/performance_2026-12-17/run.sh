#!/usr/bin/env bash
# Regenerates this folder's *.txt records (2-core VM, jemalloc as the CLIs use it). Needs:
#   ZOO_CACHE  a zoo cache:        python -m nmb_lightning.preprocess (data/zoo seed 0, embedder=zeros)
#   TB_CACHE   a Truebones cache:  the same on ../shared/data/truebones (keep_bvh=false)
#   BEFORE     a worktree of 98789f0 (the session start): git worktree add $BEFORE 98789f0
set -eu
cd "$(dirname "$0")"
export LD_PRELOAD=${LD_PRELOAD:-/usr/lib/x86_64-linux-gnu/libjemalloc.so.2}
export MALLOC_CONF=${MALLOC_CONF:-retain:true,dirty_decay_ms:-1,muzzy_decay_ms:-1}
py=${PYTHON:-python}
PYTHONPATH=$BEFORE $py paper_step.py 4 > train_before.txt          # the paper step before
PYTHONPATH=$BEFORE $py saved.py "$TB_CACHE" > saved_before.txt       # kept activations before
$py saved.py "$TB_CACHE" > saved_lean.txt                            # lean blocks
RECOMPUTE=1 $py saved.py "$TB_CACHE" > saved_recompute.txt           # + recompute_ffn
$py lean_check.py "$ZOO_CACHE" > lean_check.txt                      # bit-identical gradients
$py prof_train.py > prof_train.txt 2>/dev/null                       # the step's profile
$py prof_copy.py > prof_copy.txt 2>/dev/null                         # where copy_ comes from
$py maskbench.py > maskbench.txt || true                             # bool-mask multiply variants
$py inv_split.py > inv_split.txt                                     # inversion padded vs alone
$py eval_reuse.py 16 0 1 > eval_reuse.txt && $py eval_reuse.py 16 1 1 >> eval_reuse.txt
# eval_ab.py 3 > eval_ab.txt and eval70.py > eval70.txt (3 and 7 minutes) and the band-attention
# timing (band_bench.py against band_attempt.py + band_attention.diff applied) were run once;
# their outputs are committed as they printed.
$py -c "
import json
a, b = (json.load(open(f'metrics_16_{r}_1.json')) for r in (0, 1))
print('max relative difference of every metric mean and std, reuse vs not:',
      max(abs(a[s][m][k] - b[s][m][k]) / max(1e-9, abs(a[s][m][k]))
          for s in a for m in a[s] for k in ('mean', 'std')))" >> eval_reuse.txt
$py pairs_count.py > pairs_count.txt                             # clips per pair list
