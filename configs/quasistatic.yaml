# Is the biaxial test quasi-static at the paper's sizes?  The driven walls' standing wave (issue 22) against
# the shear's start and the absorbing walls: s = 0.5, b = 1, the demo's settings otherwise (I = 1e-3,
# kappa = 1e4), to 15 % strain, window from 8 %; one seed.  6 runs, two packings (the three boundaries of a
# size share one).  ~25 min on 2 cores.
#   granscalp sweep configs/quasistatic.yaml && granscalp summary runs/quasistatic
campaign:
  name: quasistatic
  out: runs/quasistatic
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
  zip:
    # (a) the paper's walls; ramped start; (b) ramped start and absorbing walls
    loading.start: [impulsive, ramp, ramp]
    loading.absorber: [null, null, 0.4]
