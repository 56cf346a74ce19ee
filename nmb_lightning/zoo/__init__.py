"""The procedural creature zoo, the project's embedded default dataset: rigs of five topology
families (:mod:`.rigs`), gait parameters and tracks (:mod:`.gaits`), rendering to BVH motion
(:mod:`.render`), the zoo's folder with its ground truth (:mod:`.generate`), and the data
folder's copy, generated on first use (:mod:`.folder`)."""

from .folder import ZOO_MARKER, ensure_zoo, zoo_raw_dir
from .generate import VERSION, generate_zoo

__all__ = ["VERSION", "ZOO_MARKER", "ensure_zoo", "generate_zoo", "zoo_raw_dir"]
