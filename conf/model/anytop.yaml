# The AnyTop baseline: the decoder alone, no semantic encoder or modulation.
defaults:
  - nmb
  - _self_
net:
  kind: anytop
