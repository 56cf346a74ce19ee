# Where data, caches and runs live. NMB_DATA_DIR overrides the data root.
data_dir: ${oc.env:NMB_DATA_DIR,${oc.env:HOME}/.cache/nmb_lightning}
