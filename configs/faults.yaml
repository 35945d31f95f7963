# Small runs (200 disks, 1.5 % axial strain, a few seconds each) for the fault and Slurm tests.
campaign:
  name: faults
sample:
  n_particles: 200
loading:
  axial_strain: 0.015
  export_interval: 0.005
  steady_state_start: 0.0075
compaction:
  unbalanced_force: 0.05  # a packing at p, not at the paper's rest (tests/conftest.py REST says why)
sweep:
  grid:
    s: [0.3, 0.6]
