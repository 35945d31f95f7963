# Demo campaign (make campaign): the paper's study in miniature.
# 6 runs of ~1000 disks, sheared to 30 % axial strain; ~6 min on 2 cores.
campaign:
  name: demo
  out: runs/demo
sample:
  n_particles: 1000
  d_max: 0.15            # m
  shape_a: 1.0
  n_classes: 20
  seed: 1
  density: 2700.0        # kg/m^3
material:
  friction: 0.4          # grain-grain, during shear
  stiffness_level: 1.0e4 # kn / (p t)
  stiffness_ratio: 0.5   # kt / kn
effects:                 # the paper's scene: frictionless walls, a contact damper, nothing else
  wall_friction: 0.0
  contact_damping: 0.7   # normal viscous damper, fraction of critical
  gravity: null
  rolling_resistance: null
  cohesion: null
  global_damping: null
compaction:
  friction: 0.0          # frictionless compaction: dense packing
loading:
  confining_pressure: 1.0e4  # Pa
  inertial_number: 1.0e-3
  axial_strain: 0.3
  export_interval: 0.01
  steady_state_start: 0.15
execution:
  jobs: 2
sweep:
  grid:
    s: [0.2, 0.5, 0.8]
    b: [1, 3]
  replicates: 1
