# The sample's standing wave against size, with and without Cundall (non-viscous) damping of the grains
# (issue 9): 4 runs, s = 0.5, b = 1, demo settings otherwise.  ~12 min on 2 cores.
#   granscalp sweep configs/wave.yaml && granscalp summary runs/wave
campaign:
  name: wave
  out: runs/wave
sample:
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
sweep:
  grid:
    sample.n_particles: [1000, 4000]
    effects.global_damping: [null, 0.2]
