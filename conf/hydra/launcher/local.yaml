# Parallel jobs on this machine's cores (joblib/loky processes). One job per 2 cores by default:
# each job trains with torch threads = cores / n_jobs (see `threads` in config.yaml).
defaults:
  - joblib

n_jobs: ${oc.decode:${oc.env:DABI_JOBS,2}}
prefer: processes
backend: loky
