# How much rest does the shear need?  (issue 23: the compaction's step count is set by its rest to
# compaction.unbalanced_force, not by its approach; BENCHMARKS.md "Compaction by growth, a probe".)  One seed's
# three packings are one compaction trajectory stopped at three unbalanced forces (same placement, same engine:
# a looser rest is an earlier state of the same run), each sheared the paper's way; compare (q/p)*, the peak,
# phi, z and the start gap seed by seed against the default 0.01.  1,000 disks, s = 0.5, b = 1, to 15 % strain,
# window from 8 % (configs/quasistatic_bias.yaml's test).  17 min 52 s on 2 cores (2026-12-19); the table and
# its reading in BENCHMARKS.md "How much rest the shear needs", the rows in docs/measurements/rest_criterion.csv.
#   granscalp sweep configs/rest_criterion.yaml
#   python -m benchmarks.quasistatic runs/rest_criterion      # rows, and each rest against 0.01 seed by seed
#   granscalp sweep configs/rest_criterion.yaml --set loading.start=ramp --set loading.absorber=0.4 \
#       --out runs/rest_criterion_absorbing                  # the same with the absorbing walls (18 min)
#   python -m benchmarks.quasistatic runs/rest_criterion_absorbing --reference ramp/0.4
campaign:
  name: rest_criterion
  out: runs/rest_criterion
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
    compaction.unbalanced_force: [0.01, 0.05, 0.2]
  replicates: 6
