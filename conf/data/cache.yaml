# An existing preprocessed cache (data.cache_dir=...), e.g. one imported from AnyTop.
defaults:
  - zoo
  - _self_
raw_dir: null
cache_dir: ???
