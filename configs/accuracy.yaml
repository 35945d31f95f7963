# The accuracy-cost study (granscalp accuracy configs/accuracy.yaml): ~25 min on 2 cores.
# Around the reference setting below (400 disks, I = 1e-3, kappa = 1e4, c = 0.25, double), each knob of
# accuracy.knobs is varied alone, at s = 0.2 and s = 0.8, 3 seeds per setting (72 runs).
# Each knob's list runs from the cheapest value to the most accurate; deviations are taken from the last.
campaign:
  name: accuracy
  out: runs/accuracy
sample:
  n_particles: 400
  d_max: 0.15            # m
  shape_a: 1.0
  shape_b: 1.0
  n_classes: 20
  seed: 1
material:
  friction: 0.4
  stiffness_level: 1.0e4 # kappa = kn / (p t)
compaction:
  friction: 0.0
loading:
  confining_pressure: 1.0e4  # Pa
  inertial_number: 1.0e-3
  axial_strain: 0.25
  steady_state_start: 0.12
  export_interval: 0.025
  min_independent_samples: 15  # lets loading.target_ci stop a run within 0.25 of strain at this size
engine:
  build: double
  timestep_cap: 0.25
execution:
  jobs: 2
accuracy:
  knobs:
    sample.n_particles: [200, 400, 800]
    loading.inertial_number: [4.0e-3, 2.0e-3, 1.0e-3]
    material.stiffness_level: [1.0e3, 1.0e4, 3.0e4]
    engine.timestep_cap: [0.25, 0.15]
    engine.build: [double, longdouble]
    loading.inertial_diameter: [mean, area_mean]   # I on the number mean (reference) or area-weighted mean
    loading.target_ci: [0.04, 0.02, null]          # stop each run at this 95 % half-width; null: full strain
  tolerances: [0.02, 0.01]
sweep:
  grid:
    s: [0.2, 0.8]
  replicates: 3
