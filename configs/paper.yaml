# The paper's grid (Estrada et al.): s in {0.2, ..., 0.9}, b in {1, ..., 5}, a = 1, mu = 0.4, mu_wall = 0.
# Sample sizes as in the paper: 10,000 disks at b = 1 up to ~70,000 at b = 5 (the paper gives only the
# two ends; the values between are interpolated linearly).  25 runs; meant for a cluster:
# at the measured ~0.67e6 particle-steps/s per core at 70,000 disks, one b = 5, s = 0.9 run is ~8 h of one
# core (`granscalp sweep configs/paper.yaml --dry-run` prints each run's estimate).
campaign:
  name: paper
  out: runs/paper
sample:
  d_max: 0.15            # m
  shape_a: 1.0
  n_classes: 20
  seed: 1
  density: 2700.0        # kg/m^3
  initial_solid_fraction: 0.5
material:
  friction: 0.4
  stiffness_level: 1.0e4 # kn / (p t): rigid-grain regime (overlap ~ 1e-4 d)
  stiffness_ratio: 0.5
effects:                 # the paper's scene: frictionless walls, a contact damper, nothing else
  wall_friction: 0.0
  contact_damping: 0.7   # normal viscous damper, fraction of critical
  gravity: null
  rolling_resistance: null
  cohesion: null
  global_damping: null
compaction:
  friction: 0.0
  max_steps: 50000000
loading:
  confining_pressure: 1.0e4  # Pa
  inertial_number: 1.0e-3    # quasi-static
  start: ramp                # quasi-static at this size: the walls' speed ramped over 3 periods of the
  absorber: 0.4              # sample's wave and dashpots on the walls' fluctuations (README, issue 22);
                             # the paper's own drive: start: impulsive, absorber: null
  axial_strain: 0.3
  export_interval: 0.01
  steady_state_start: 0.15
sweep:
  grid:
    s: [0.2, 0.4, 0.6, 0.8, 0.9]
  zip:
    b: [1, 2, 3, 4, 5]
    sample.n_particles: [10000, 25000, 40000, 55000, 70000]
execution:
  jobs: 2
  checkpoint_minutes: 30     # a run longer than its job resumes from its checkpoint in the next one
slurm:                       # granscalp sweep configs/paper.yaml --backend slurm
  time: "24:00:00"           # what clusters grant; longer runs go on across requeued jobs
  signal_seconds: 300        # warning before the limit: checkpoint, requeue
  max_requeues: 20
  # auto (the default): 1.5x the largest run's predicted peak, from the measured runs of granscalp/memory.json
  # (BENCHMARKS.md, "Memory and files"): here the 70,000-disk run making its packing, engine ~0.9 GB, the host's
  # result.h5 of 32 snapshots ~1.1 GB after the engine exits; `--dry-run --backend slurm` prints it.
  mem: auto
  # One core per run, as engine.threads (default 1): the cheapest in core-hours.  2 threads ran the shear 1.3x
  # faster at 10,000 disks, 1.6-1.7x at 30,000, 1.4-1.7x at 70,000 (the tiled-cell probe: 2.1x at 16,000 and
  # 1.65-1.77x at 64,000, BENCHMARKS.md "What holds the second thread back"); to use them set engine.threads: 2 AND
  # cpus_per_task: 2 (a thread without a core of its own made the run ~10x slower here).
  cpus_per_task: 1
  max_concurrent: 25
