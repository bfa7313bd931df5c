name: small
base: default.yaml
seed: 1
trials_per_cell: [2, 3]
set:
  calibration.views: 6
axes:
  errors.grasp: [true, false]
