# The two numerical choices the accuracy study could not resolve at 400 disks, at 4,000 disks with the absorbing
# walls (issue 22): the stiffness level kappa = kn / (p t) at 1e3 and 1e5 and the inertial number I at 5e-4, each
# against the reference setting (kappa 1e4, I 1e-3: configs/quasistatic_bias.yaml's absorbing walls at 4,000
# disks), seed by seed; the reference is in the sweep (the first campaign's folder, runs/quasistatic_bias_4000,
# did not survive its machine).  I is shear-only, so a seed's I = 5e-4 run shears the reference's packing (the
# local launcher compacts it once, then starts the other); a kappa run compacts the seed's disks at its own
# stiffness.  s = 0.5, b = 1, to 15 %, window from 8 %.  kappa = 1e5 ramps over 60 estimated periods: the default 3
# started its shear violently (README, "The boundary for the paper's sizes"; guards.RAMP_ADVICE_STIFFNESS).
#   granscalp sweep configs/quasistatic_numerics.yaml                   # 40 runs, resumable (kappa 1e5: ~3x steps)
#   python -m benchmarks.quasistatic runs/quasistatic_numerics --reference ramp/0.4
campaign:
  name: quasistatic_numerics
  out: runs/quasistatic_numerics
sample:
  n_particles: 4000
  d_max: 0.15
  shape_a: 1.0
  size_span: 0.5
  seed: 1
loading:
  axial_strain: 0.15
  export_interval: 0.01
  steady_state_start: 0.08
  start: ramp
  absorber: 0.4
execution:
  jobs: 2
  checkpoint_minutes: 10
sweep:
  zip:
    material.stiffness_level: [1.0e3, 1.0e5, 1.0e4, 1.0e4]
    loading.inertial_number: [1.0e-3, 1.0e-3, 5.0e-4, 1.0e-3]
    loading.ramp_periods: [3.0, 60.0, 3.0, 3.0]
  replicates: 10
