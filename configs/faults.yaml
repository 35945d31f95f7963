# Small runs (200 disks, 1.5 % axial strain, a few seconds each) for the fault and Slurm tests.
campaign:
  name: faults
sample:
  n_particles: 200
loading:
  axial_strain: 0.015
  export_interval: 0.005
  steady_state_start: 0.0075
sweep:
  grid:
    s: [0.3, 0.6]
