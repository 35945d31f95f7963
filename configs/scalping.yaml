# Does scalping, scalp-and-replace or parallel scaling change a material's strength?
# The material is a sieve curve (configs/curves/rockfill.csv: synthetic, rockfill-like, 10-100 mm).
# The prototype is simulated in a box 8 d_max wide; each variant in a 0.4 m wide test device, where the
# disk count follows from the modified curve and the box, as in the laboratory.  4 seeds per point.
# Small N (about 260 to 870 disks), meant for 2 cores in about 10 minutes:
#   granscalp sweep configs/scalping.yaml && granscalp compare runs/scalping
# configs/scalping_paper.yaml is its counterpart at the size a report needs, for a cluster.
campaign:
  name: scalping
  out: runs/scalping
sample:
  grading: curves/rockfill.csv   # size_mm, passing_percent; relative to this file's folder
  n_classes: 20
  min_width_ratio: 6.0           # refuse a box narrower than 6 d_max (a common laboratory rule)
  seed: 1
  density: 2700.0                # kg/m^3
material:
  friction: 0.4
  stiffness_level: 1.0e4
  stiffness_ratio: 0.5
compaction:
  friction: 0.0
loading:
  confining_pressure: 1.0e4      # Pa
  inertial_number: 1.0e-3
  axial_strain: 0.2
  export_interval: 0.01
  steady_state_start: 0.1
execution:
  jobs: 2
sweep:
  zip:                           # row 1: the prototype; rows 2-5: the variants
    sample.box_width_in_dmax: [8, null, null, null, null]
    sample.device_width: [null, 0.4, 0.4, 0.4, 0.4]        # m
    sample.scalp_above: [null, 0.056, 0.040, 0.056, null]  # m
    sample.replace_from: [null, null, null, 0.020, null]   # m: scalp-and-replace between 20 and 56 mm
    sample.scale_factor: [1, 1, 1, 1, 1.5]                 # parallel scaling: sizes / 1.5 (d_max 67 mm)
  replicates: 4
  # target_difference_ci: 0.02   # add seeds until every difference is known to +-0.02 (95 %; README)
  # max_replicates: 16
