import os
import time, torch, numpy as np
from nmb_lightning.blending.engine import BlendEngine
from nmb_lightning.data.cache import open_cache
from nmb_lightning.evaluation import EvalConfig, Evaluator, make_pairs
from nmb_lightning.model import build_model
from nmb_lightning.bench.train import QUICKSTART
torch.set_num_threads(2)
cache = open_cache(os.environ["ZOO_CACHE"])
pairs = make_pairs(cache, "in_skel")[:8]
torch.manual_seed(0)
engine = BlendEngine(build_model(cache.embedding_dim, **QUICKSTART))
ev = Evaluator(engine, cache, EvalConfig(steps=20, batch_size=1, reuse_inversions=False))
sched = engine.noise_schedule(20)
tb, ts = [], []
for r, t in pairs:
    a, b = ev.subject(r), ev.subject(t)
    batch = engine.batch([a.sample(), b.sample()]); z = engine.encode(batch)
    t0=time.perf_counter(); engine.invert(batch, z, sched); tb.append(time.perf_counter()-t0)
    t0=time.perf_counter()
    for s in (a, b):
        bb = engine.batch([s.sample()]); engine.invert(bb, engine.encode(bb), sched)
    ts.append(time.perf_counter()-t0)
    print(a.n_frames, b.n_frames, a.character.n_joints, f"batched {tb[-1]:.2f}s split {ts[-1]:.2f}s")
print("total batched", sum(tb), "split", sum(ts))
