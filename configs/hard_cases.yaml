# The hard corners (issue 6): each case completes with its invariants held, or is refused before it starts
# with its reason, or (the forced blow-up) is stopped by a guard as unstable.  ~1.5 min on 2 cores.
# Each case is compacted to p and rested to an unbalanced force of 0.05 (not the paper's 0.01: the cases test
# stability, not the packing's rest) and sheared through 1 % of strain (0.8 % in float128), the steady window
# from half of it.  The suite and its copy in the cell took 145 CPU-s so, against 217 with the rest to 0.01 and
# 2 % (1.2 %) of strain (one machine, one run each).  The very stiff and float128 cases have 60 disks (150 and
# 100 before): at kn/(p t) = 1e6 a step is 10x shorter, so the 150-disk case took 186,011 + 74,501 steps, half
# the walls' suite.  In test_hard_cases that cut the walls' suite from 101 to 73 CPU-s (the cell's copy 84 and
# 79; 2026-12-20, two 10,000-disk engines on the same 2 cores, so both pairs ran slowed alike).
#
#  case              s     b   N    kn/(p t)  p (Pa)  I      phi0  build     fixed dt  strain
#  float128          0.5   1   60   1e4       1e4     1e-3   0.5   float128  -         0.008
#  very stiff        0.5   1   60   1e6       1e4     1e-3   0.5   double    -         0.01
#  size ratio 19     0.9   1   300  1e4       1e4     1e-3   0.5   double    -         0.01
#  many fines        0.6   5   400  1e4       1e4     1e-3   0.5   double    -         0.01
#  near-monodisperse 0.02  1   400  1e4       1e4     1e-3   0.5   double    -         0.01
#  soft (refused)    0.5   1   300  1e2       1e4     1e-3   0.5   double    -         0.01
#  low confinement   0.5   1   300  1e4       1e2     1e-3   0.5   double    -         0.01
#  fast (refused)    0.5   1   300  1e4       1e4     0.1    0.5   double    -         0.01
#  loose start       0.5   1   300  1e4       1e4     1e-3   0.2   double    -         0.01
#  tiny (refused)    0.5   1   30   1e4       1e4     1e-3   0.5   double    -         0.01
#  forced blow-up    0.5   1   300  1e4       1e4     1e-3   0.5   double    3.0       0.01
#  (the longest first, so that the two jobs end together)
campaign:
  name: hard_cases
  out: runs/hard_cases
loading:
  export_interval: 0.004
compaction:
  max_steps: 3000000
  unbalanced_force: 0.05
execution:
  jobs: 2
  timeout_s: 1500
sweep:
  zip:
    sample.size_span:            [0.5, 0.5, 0.9, 0.6, 0.02, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5]
    sample.shape_b:              [1, 1, 1, 5, 1, 1, 1, 1, 1, 1, 1]
    sample.n_particles:          [60, 60, 300, 400, 400, 300, 300, 300, 300, 30, 300]
    material.stiffness_level:    [1.0e4, 1.0e6, 1.0e4, 1.0e4, 1.0e4, 1.0e2, 1.0e4, 1.0e4, 1.0e4, 1.0e4, 1.0e4]
    loading.confining_pressure:  [1.0e4, 1.0e4, 1.0e4, 1.0e4, 1.0e4, 1.0e4, 1.0e2, 1.0e4, 1.0e4, 1.0e4, 1.0e4]
    loading.inertial_number:     [1.0e-3, 1.0e-3, 1.0e-3, 1.0e-3, 1.0e-3, 1.0e-3, 1.0e-3, 0.1, 1.0e-3, 1.0e-3, 1.0e-3]
    sample.initial_solid_fraction: [0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.2, 0.5, 0.5]
    engine.build:                [float128, double, double, double, double, double, double, double, double, double, double]
    engine.fixed_timestep:       [null, null, null, null, null, null, null, null, null, null, 3.0]
    loading.axial_strain:        [0.008, 0.01, 0.01, 0.01, 0.01, 0.01, 0.01, 0.01, 0.01, 0.01, 0.01]
    loading.steady_state_start:  [0.004, 0.005, 0.005, 0.005, 0.005, 0.005, 0.005, 0.005, 0.005, 0.005, 0.005]
