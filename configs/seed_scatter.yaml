# The seed-to-seed scatter of (q/p)* against the sample's size (issue 24): s = 0.5, b = 1, the settings of
# configs/quasistatic_bias.yaml (to 15 % strain, window from 8 %), the paper's walls and the absorbing walls of a
# seed on its packing, 10 seeds at 400 and 2,000 disks.  The sizes 1,000, 4,000 and 10,000 are that config's
# campaigns; the table of all of them is docs/measurements/seed_scatter.csv, its fit granscalp/seed_scatter.json
# (python -m benchmarks.scatter, README "Seeds or disks").
#   granscalp sweep configs/seed_scatter.yaml          # ~1.5 h on 2 cores; resumable
#   python -m benchmarks.scatter runs/seed_scatter
campaign:
  name: seed_scatter
  out: runs/seed_scatter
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
    sample.n_particles: [400, 2000]
  zip:
    loading.start: [impulsive, ramp]
    loading.absorber: [null, 0.4]
  replicates: 10
