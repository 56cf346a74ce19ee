import os
from nmb_lightning.data.cache import open_cache
from nmb_lightning.evaluation import make_pairs

cache = open_cache(os.environ["ZOO_CACHE"])
ins, xs = make_pairs(cache, "in_skel"), make_pairs(cache, "x_skel")
print(len(ins), "in-skeleton pairs,", len({s for p in ins for s in p}), "distinct clips;",
      len(xs), "cross pairs, references shared with in-skeleton:",
      len({p[0] for p in xs} & {p[0] for p in ins}))
