# The absorbing walls' factor (issue 22): 1,000 disks, s = 0.5, b = 1, the demo's settings otherwise, ramped
# start, to 15 % strain, window from 8 %; one seed, one packing.  ~10 min on 2 cores.
#   granscalp sweep configs/absorber_factors.yaml && python -m benchmarks.quasistatic runs/absorber_factors
campaign:
  name: absorber_factors
  out: runs/absorber_factors
sample:
  n_particles: 1000
  d_max: 0.15
  shape_a: 1.0
  size_span: 0.5
  seed: 1
loading:
  axial_strain: 0.15
  export_interval: 0.01
  steady_state_start: 0.08
  start: ramp
execution:
  jobs: 2
sweep:
  grid:
    loading.absorber: [0.2, 0.4, 0.7, 1.0]
