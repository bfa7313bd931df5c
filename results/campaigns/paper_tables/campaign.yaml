# The paper's Tables I and II (Tian et al., ICRA 2020): 12 phantom and 13
# porcine-skin trials at full resolution, every error source on, random
# wounds over the paper's ranges. Regenerate with
#   octsuture campaign run campaigns/paper_tables.yaml --jobs 2
#   octsuture campaign merge results/campaigns/paper_tables
#   octsuture campaign tables results/campaigns/paper_tables
name: paper_tables
base: ../scenarios/default.yaml
seed: 61283                        # a seed no study used before
trials_per_cell: [12, 13]          # one count per cell: phantom, porcine skin
axes:
  tissue.material: [phantom, porcine_skin]
wounds:
  random: true
  shapes: [v, u, notch, random]
  width_m: [2.5e-3, 5.1e-3]
  depth_m: [1.2e-3, 3.1e-3]
  tilt_rad: 0.15707963267948966    # ±9° about both horizontal axes
resources:
  cpus: 2
  memory_gb: 2
  time_min: 10
