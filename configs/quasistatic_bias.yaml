# Did the standing wave bias (q/p)*?  The paper's walls against a ramped start with absorbing walls (issue 22),
# seed by seed on the same packing (the two boundaries of a seed share it: the start and the absorber are
# shear-only): s = 0.5, b = 1, the demo's settings otherwise, to 15 % strain, window from 8 %.
#   granscalp sweep configs/quasistatic_bias.yaml                     # 1,000 disks, 10 seeds: ~40 min on 2 cores
#   granscalp sweep configs/quasistatic_bias.yaml --set sample.n_particles=4000 \
#       --out runs/quasistatic_bias_4000                               # 4,000 disks: ~3.5 h on 2 cores; resumable
#   python -m benchmarks.quasistatic runs/quasistatic_bias
campaign:
  name: quasistatic_bias
  out: runs/quasistatic_bias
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
  zip:
    loading.start: [impulsive, ramp]
    loading.absorber: [null, 0.4]
  replicates: 10
