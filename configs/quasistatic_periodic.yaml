# Did the walls bias (q/p)*?  configs/quasistatic_bias.yaml's samples (the same seeds: the same disks) compacted and
# sheared in a periodic cell (issue 22): no wall, no wave from a wall, the start affine by construction.
#   granscalp sweep configs/quasistatic_periodic.yaml                  # 1,000 disks, 10 seeds: ~40 min on 2 cores
#   granscalp sweep configs/quasistatic_periodic.yaml --set sample.n_particles=4000 \
#       --out runs/quasistatic_periodic_4000                          # 4,000 disks; resumable
#   python -m benchmarks.quasistatic runs/quasistatic_bias runs/quasistatic_periodic
campaign:
  name: quasistatic_periodic
  out: runs/quasistatic_periodic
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
execution:
  jobs: 2
sweep:
  grid:
    loading.boundary: [periodic]
  replicates: 10
