# Issue 23: does the time-step stability table of benchmarks/timestep.py (300 disks, b = 1) hold at the paper's
# sizes and shapes?  The broadest grading (s = 0.8) at 4,000 disks, b = 1 and b = 5, at the factor measured
# stable at 300 disks (c = 0.5) and at the first one measured unstable there (0.55); dt = c sqrt(m_min / kn) in
# every stage, the dashpot on.  As in the benchmark, "unstable" is a compaction that never comes to rest (within
# compaction.max_steps) or a guard that trips.
#   granscalp sweep configs/timestep_stability.yaml        # 4 runs, one at a time
# Measured 2026-12-20 (BENCHMARKS.md, time-step stability): c = 0.5 at b = 1 never came to rest (stable at 300
# disks); 0.45 (--set 'sweep.grid={s: [0.8], b: [1.0], engine.fixed_timestep: [0.45]}') did, in 49,511 steps.
campaign:
  name: timestep_stability
  out: runs/timestep_stability
sample:
  n_particles: 4000
  seed: 1
loading:
  axial_strain: 0.02
  export_interval: 0.005
  steady_state_start: 0.01
compaction:
  max_steps: 300000
guards:
  check_period: 200
execution:
  jobs: 1
sweep:
  grid:
    s: [0.8]
    b: [1.0, 5.0]
    engine.fixed_timestep: [0.5, 0.55]
