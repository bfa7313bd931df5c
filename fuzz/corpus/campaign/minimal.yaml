name: m
base: x.yaml
seed: 0
trials_per_cell: 1
