# The Truebones Zoo download (<root>/<Character>/*.bvh): set data.raw_dir or NMB_TRUEBONES_DIR.
defaults:
  - zoo
  - _self_
raw_dir: ${oc.env:NMB_TRUEBONES_DIR,???}
