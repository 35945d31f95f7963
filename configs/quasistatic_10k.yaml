# The standing wave at 10,000 disks, the paper's walls against a ramped start with absorbing walls (issue 22):
# s = 0.5, b = 1, the demo's settings otherwise, to 15 % strain, window from 8 %; one seed, one packing.
# About 1 h on 2 cores (compaction ~15 min of it); checkpointed, so a stopped sweep resumes where it was.
#   granscalp sweep configs/quasistatic_10k.yaml && python -m benchmarks.quasistatic runs/quasistatic_10k
campaign:
  name: quasistatic_10k
  out: runs/quasistatic_10k
sample:
  n_particles: 10000
  d_max: 0.15
  shape_a: 1.0
  size_span: 0.5
  seed: 1
loading:
  axial_strain: 0.15
  export_interval: 0.01
  steady_state_start: 0.08
execution:
  jobs: 2
  checkpoint_minutes: 10
sweep:
  zip:
    loading.start: [impulsive, ramp]
    loading.absorber: [null, 0.4]
