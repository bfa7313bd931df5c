# A small grid at the test resolution (400 x 360 A-scans a volume, six
# calibration views): two materials x two grasp-error magnitudes, three
# trials a cell, random wounds. The campaign engines' own check:
#   octsuture campaign run campaigns/test_grid.yaml --jobs 2
name: test_grid
base: ../scenarios/default.yaml    # (relative to this file)
seed: 20261224                     # each trial's seed is drawn from it, the cell and the trial's index
trials_per_cell: 3
set:                               # applied to every cell
  oct.samples: [400, 1327, 360]
  calibration.views: 6
axes:                              # crossed into cells, the first slowest
  tissue.material: [phantom, porcine_skin]
  grasp.error.arc_position_m: [0.5e-3, 2.0e-3]   # half-width of the grasp's position error along the arc (m)
wounds:                            # each trial's wound drawn at random (as `octsuture run --random-wounds`)
  random: true
  shapes: [v, u, notch, random]
  width_m: [2.5e-3, 5.1e-3]
  depth_m: [1.2e-3, 3.1e-3]
  tilt_rad: 0.15707963267948966    # ±9° about both horizontal axes
resources:                         # what one trial asks of a machine (the SLURM engine's request)
  cpus: 2
  memory_gb: 2
  time_min: 20
