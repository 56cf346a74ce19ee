# Where data, caches and runs live. NMB_DATA_DIR / NMB_LOG_DIR override the roots.
data_dir: ${oc.env:NMB_DATA_DIR,${oc.env:HOME}/.cache/nmb_lightning}
log_dir: ${oc.env:NMB_LOG_DIR,outputs}
output_dir: ${hydra:runtime.output_dir}
