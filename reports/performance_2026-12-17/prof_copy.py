import os
import torch, collections
from torch.profiler import profile
from nmb_lightning.data.datamodule import MotionDataModule
from nmb_lightning.lit import NMBLitModule
from nmb_lightning.model import build_model
torch.manual_seed(0); torch.set_num_threads(2)
dm = MotionDataModule(raw_dir=None, cache_dir=os.environ["TB_CACHE"], embedder="zeros", batch_size=10); dm.setup()
b = next(iter(dm.train_dataloader()))
m = NMBLitModule(build_model(dm.embedding_dim, recompute_ffn=True), optimizer=lambda params: torch.optim.AdamW(params, lr=1e-4)); m.train()
def step():
    loss = m._loss(b)["loss"]; loss.backward()
step()
with profile(with_stack=True, record_shapes=False) as p:
    step()
agg = collections.Counter()
for e in p.events():
    if e.name == "aten::copy_":
        chain, q = [], e.cpu_parent
        while q is not None and len(chain) < 3:
            chain.append(q.name); q = q.cpu_parent
        agg[" < ".join(chain)] += e.cpu_time_total
tot = sum(agg.values())
for k, v in agg.most_common(12): print(f"{v/1e3:8.1f} ms {100*v/tot:5.1f}%  {k}")
