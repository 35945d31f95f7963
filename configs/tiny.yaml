# A tiny campaign for tests and smoke checks: 2 runs of 200 disks to 4 % axial strain.
campaign:
  name: tiny
sample:
  n_particles: 200
  size_span: 0.5
loading:
  axial_strain: 0.04
  export_interval: 0.005
  steady_state_start: 0.02
  inertial_number: 0.005
sweep:
  grid:
    s: [0.2, 0.6]
