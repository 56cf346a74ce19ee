import os
import torch, collections, sys, traceback
from nmb_lightning.data.datamodule import MotionDataModule
from nmb_lightning.lit import NMBLitModule
from nmb_lightning.model import build_model
torch.manual_seed(0); torch.set_num_threads(2)
dm = MotionDataModule(raw_dir=None, cache_dir=sys.argv[1], embedder="zeros", batch_size=10); dm.setup()
b = next(iter(dm.train_dataloader()))
module = NMBLitModule(build_model(dm.embedding_dim, **({'recompute_ffn': True} if os.environ.get('RECOMPUTE') else {})), optimizer=lambda p: torch.optim.AdamW(p, lr=1e-4)); module.train()
seen = {}; by = collections.Counter()
def where():
    for fr in reversed(traceback.extract_stack()[:-2]):
        if "nmb_lightning" in fr.filename:
            return f"{fr.filename.split('nmb_lightning/')[1]}:{fr.lineno} {fr.line.strip()[:60]}"
    return "?"
def pack(t):
    st = t.untyped_storage()
    key = st.data_ptr()
    if key not in seen:
        seen[key] = st.nbytes()
        by[where()] += st.nbytes()
    return t
with torch.autograd.graph.saved_tensors_hooks(pack, lambda t: t):
    loss = module._loss(b)["loss"]
print("J", b.motion.shape, "saved total GB", sum(seen.values())/2**30)
for k, v in by.most_common(25): print(f"{v/2**20:9.1f} MB  {k}")
