import os
import torch, sys
from torch.profiler import profile
from nmb_lightning.data.datamodule import MotionDataModule
from nmb_lightning.lit import NMBLitModule
from nmb_lightning.model import build_model
torch.manual_seed(0); torch.set_num_threads(2)
dm = MotionDataModule(raw_dir=None, cache_dir=os.environ["TB_CACHE"], embedder="zeros", batch_size=10); dm.setup()
bs = []
while len(bs) < 3:
    bs += list(dm.train_dataloader())
bs = bs[:3]
m = NMBLitModule(build_model(dm.embedding_dim, recompute_ffn=True), optimizer=lambda params: torch.optim.AdamW(params, lr=1e-4)); m.train()
opt = m.configure_optimizers()
def step(b):
    loss = m._loss(b)["loss"]; opt.zero_grad(); loss.backward(); opt.step()
step(bs[0])
with profile() as p:
    for b in bs[1:]: step(b)
ka = p.key_averages()
tot = sum(e.self_cpu_time_total for e in ka)
rows = sorted(ka, key=lambda e: -e.self_cpu_time_total)[:14]
for e in rows: print(f"{100*e.self_cpu_time_total/tot:5.1f}%  {e.key}  ({e.count} calls)")
mm = sum(e.self_cpu_time_total for e in ka if e.key in ("aten::mm","aten::bmm","aten::addmm","aten::_scaled_dot_product_flash_attention_for_cpu"))
print(f"matmul-like share {100*mm/tot:.1f}%")
