import os
import time, sys
from pathlib import Path
import torch
from nmb_lightning.blending.engine import BlendEngine
from nmb_lightning.data.cache import open_cache
from nmb_lightning.evaluation import EvalConfig, Evaluator, evaluate_pairs, make_pairs
from nmb_lightning.model import build_model
from nmb_lightning.bench.train import QUICKSTART
torch.set_num_threads(2)
cache = open_cache(os.environ["ZOO_CACHE"])
n = int(sys.argv[1]); reuse = sys.argv[2] == "1"; bs = int(sys.argv[3])
res = {}
for setting, kind in (("in_skel","in_skel"), ("cross","x_skel")):
    pairs = make_pairs(cache, kind)[:n]
    res[setting] = pairs
torch.manual_seed(0)
engine = BlendEngine(build_model(cache.embedding_dim, **QUICKSTART))
ev = Evaluator(engine, cache, EvalConfig(steps=20, batch_size=bs, reuse_inversions=reuse, repetitions=5))
for p in res.values():
    for spec in {s.split("/")[0] for pair in p for s in pair}: ev.character(spec)
out = {}
for setting in res:
    t0 = time.perf_counter()
    r = evaluate_pairs(ev, setting, "ours_ddim", res[setting])
    dt = time.perf_counter() - t0
    out[setting] = r
    print(setting, "reuse", reuse, "bs", bs, f"{r['pairs']/dt*60:.2f} pairs/min", f"{dt:.1f}s", "cache", None if engine.inversions is None else (len(engine.inversions), engine.inversions.hits, engine.inversions.misses), flush=True)
import json
json.dump({k: v["metrics"] for k, v in out.items()}, open(f"metrics_{n}_{int(reuse)}_{bs}.json","w"))
