# A tiny campaign for tests and smoke checks: 2 runs of 300 disks to 4 % axial strain.
campaign:
  name: tiny
sample:
  n_particles: 300
  size_span: 0.5
loading:
  axial_strain: 0.04
  export_interval: 0.005
  steady_state_start: 0.02
  inertial_number: 1.0e-3
sweep:
  grid:
    s: [0.2, 0.6]
