# configs/scalping.yaml at the size a report needs, for a cluster:
#   granscalp sweep configs/scalping_paper.yaml --backend slurm   (then `granscalp collect`, `granscalp compare`)
# The prototype (configs/curves/rockfill.csv, synthetic, 10-100 mm) in a box 30 d_max wide; the variants in
# a 1.5 m device (15 d_max of the unmodified curve), where the count follows from each curve and the box.
# 8 seeds per point, 30 % axial strain.  `--dry-run` prints the core-hours per run and in all.
campaign:
  name: scalping_paper
  out: runs/scalping_paper
sample:
  grading: curves/rockfill.csv
  n_classes: 20
  min_width_ratio: 6.0
  seed: 1
  density: 2700.0
material:
  friction: 0.4
  stiffness_level: 1.0e4
  stiffness_ratio: 0.5
compaction:
  friction: 0.0
  max_steps: 50000000
loading:
  confining_pressure: 1.0e4
  inertial_number: 1.0e-3
  start: ramp                # quasi-static at this size: the walls' speed ramped over 3 periods of the
  absorber: 0.4              # sample's wave and dashpots on the walls' fluctuations (README, issue 22);
                             # the paper's own drive: start: impulsive, absorber: null
  axial_strain: 0.3
  export_interval: 0.01
  steady_state_start: 0.15
execution:
  jobs: 2
  checkpoint_minutes: 30
sweep:
  zip:                           # row 1: the prototype; row 2: the unmodified curve in the device; 3-6: variants
    sample.box_width_in_dmax: [30, null, null, null, null, null]
    sample.device_width: [null, 1.5, 1.5, 1.5, 1.5, 1.5]          # m
    sample.scalp_above: [null, null, 0.056, 0.040, 0.056, null]   # m
    sample.replace_from: [null, null, null, null, 0.020, null]    # m
    sample.scale_factor: [1, 1, 1, 1, 1, 1.5]
  replicates: 8
slurm:
  time: "24:00:00"
  signal_seconds: 300
  max_requeues: 20
  mem: auto                  # 1.5x the largest run's predicted peak (granscalp/memory.json)
  cpus_per_task: 1
  max_concurrent: 48
