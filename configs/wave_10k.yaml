# The standing wave at the paper's b = 1 size (issue 9): one run of 10,000 disks, s = 0.2, b = 1, demo
# settings, to 30 % axial strain (about 30-40 min on one core).
#   granscalp sweep configs/wave_10k.yaml && granscalp summary runs/wave_10k
campaign:
  name: wave_10k
  out: runs/wave_10k
sample:
  n_particles: 10000
  d_max: 0.15
  shape_a: 1.0
  seed: 1
execution:
  jobs: 1
sweep:
  grid:
    s: [0.2]
