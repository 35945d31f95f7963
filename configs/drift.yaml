# Is the demo's window steady, or does the drift test fire too often (issue 22, item 4)?  The demo's settings
# (1,000 disks, I = 1e-3, kappa = 1e4), s = 0.2 and 0.8 at b = 1, four seeds each, sheared to 60 % axial strain:
# windows cut from the series at 15-30 %, 30-45 % and 45-60 % (python -m benchmarks.drift runs/drift).
# 8 runs, ~25 min on 2 cores.
#   granscalp sweep configs/drift.yaml && python -m benchmarks.drift runs/drift
campaign:
  name: drift
  out: runs/drift
sample:
  n_particles: 1000
  d_max: 0.15
  shape_a: 1.0
  seed: 1
loading:
  axial_strain: 0.6
  export_interval: 0.03
  steady_state_start: 0.15
execution:
  jobs: 2
sweep:
  grid:
    s: [0.2, 0.8]
    b: [1]
  replicates: 4
