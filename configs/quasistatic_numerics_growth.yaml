# Issue 22's kappa = 1e3 at 4,000 disks, with the compaction by growth (issue 23's lead, compaction.method: growth):
# under the paper's servo 2 of 4 compactions at kappa = 1e3 tripped the overlap guard (the walls arrive at speed;
# configs/quasistatic_numerics.yaml).  Here both stiffness levels are compacted by growth, so that kappa = 1e3 and
# the kappa = 1e4 reference share the protocol; the reference also measures growth against the servo, seed by seed
# (the servo's rows: docs/measurements/quasistatic_numerics_4000.csv).  growth_inertial_number 0.03: at 1,000 disks
# the default 0.1 overshot p by +0.70 at kappa = 1e3 (+1.1-1.5 at 4,000), 0.03 by +0.12 (README, "What a run is").
# The absorbing walls, s = 0.5, b = 1, to 15 %, window from 8 %; two seeds a campaign, resumable:
#   granscalp sweep configs/quasistatic_numerics_growth.yaml --set sample.seed=1 --set sweep.replicates=2 \
#       --out runs/qn_growth03_seed1                       # then seed=3 into runs/qn_growth03_seed3, ...
#   python -m benchmarks.quasistatic docs/measurements/quasistatic_numerics_4000.csv runs/qn_growth03_seed1 \
#       --reference ramp/0.4
# kappa = 1e5 against 1e4 at a 60-period ramp (the default 3 starts a kappa = 1e5 shear violently; README), into the
# same folders (the kappa = 1e4 packings are reused, the ramp being shear-only):
#   granscalp sweep configs/quasistatic_numerics_growth.yaml --set loading.ramp_periods=60 \
#       --set 'sweep.zip={material.stiffness_level: [1.0e5, 1.0e4], loading.inertial_number: [1.0e-3, 1.0e-3]}' \
#       --set sample.seed=1 --set sweep.replicates=2 --out runs/qn_growth03_seed1     # then seed=3, 5
#   python -m benchmarks.quasistatic docs/measurements/quasistatic_numerics_4000.csv \
#       --reference "ramp/0.4/ramp 60/growth"
campaign:
  name: quasistatic_numerics_growth
  out: runs/quasistatic_numerics_growth
sample:
  n_particles: 4000
  d_max: 0.15
  shape_a: 1.0
  size_span: 0.5
  seed: 1
compaction:
  method: growth
  growth_inertial_number: 0.03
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
    material.stiffness_level: [1.0e4, 1.0e3]
    loading.inertial_number: [1.0e-3, 1.0e-3]
  replicates: 10
