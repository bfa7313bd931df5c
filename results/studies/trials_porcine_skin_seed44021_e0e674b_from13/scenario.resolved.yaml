# Resolved scenario: every key, defaults included.
# Made by: octsuture run scenarios/default.yaml --set tissue.material=porcine_skin --seed 44021
# At: 2026-12-23 03:56:57 UTC

name: default
seed: 44021
backend: sim
robot:
  urdf: models/irb120/irb120_suturing.urdf
  X_LW:
    xyz_m: [0.0, 0.0, 0.0]
    rpy_rad: [0.0, 0.0, 0.0]
  q_home_rad: [-0.347018448, 0.755048451, 0.612280613, -1.91120174, -1.63957237, -2.22496722]
  repeatability_m: 1e-05
needle:
  arc_length_m: 0.013
  width_m: 0.000448
  tip_length_m: 0.001
  cloud_spacing_m: 4e-05
grasp:
  arc_position_m: 0.01
  tilt_rad: 0.0
  twist_rad: 0.0
  error:
    arc_position_m: 0.001
    tilt_rad: 0.17453292519943295
    twist_rad: 0.0
oct:
  X_LO:
    xyz_m: [0.295, 0.115, 0.205]
    rpy_rad: [-1.5707963267948966, 0.0, 0.0]
  field_of_view_m: [0.01, 0.00715, 0.01]
  samples: [800, 1327, 725]
  placement_error:
    position_m: 0.002
    angle_rad: 0.08726646259971647
  head_O:
    center_m: [0.005, -0.085, 0.005]
    rpy_rad: [0.0, 0.0, 0.0]
    size_m: [0.07, 0.11, 0.07]
  sweep:
    k_samples: 2688
    centre_wavelength_m: 1.06e-06
    source_fwhm_m: 4.8e-08
    nonlinearity: 0.0
    rolloff_6db_m: 0.004
    adc_bits: 12
    adc_offset_counts: 2048.0
    dc_residual_counts: 150.0
    fringe_counts: 40000.0
    thermal_noise_counts: 2.0
    shot_noise_counts: 2.0
  optics:
    geometry: telecentric
    fan_pivot_m: 0.05
    beam_start_m: 0.03
    numerical_aperture: 0.05
    metal_reflectance: 0.6
    metal_diffuse: 0.001
    surface_reflectance: 1e-04
    backscatter_per_m: 0.1
    suture_reflectance: 2e-04
    suture_attenuation_per_m: 20000.0
  processing:
    background: bscan_mean
    window: hann
    dispersion_a2: 0.0
    crop_start: 0
    db_min: 55.0
    db_max: 115.0
scene:
  table:
    center_m: [0.2, 0.0, -0.025]
    rpy_rad: [0.0, 0.0, 0.0]
    size_m: [1.2, 1.0, 0.05]
  stage:
    center_m: [0.3, 0.12, 0.09825]
    rpy_rad: [0.0, 0.0, 0.0]
    size_m: [0.05, 0.05, 0.1965]
  tissue_block:
    center_m: [0.3, 0.12, 0.1995]
    rpy_rad: [0.0, 0.0, 0.0]
    size_m: [0.014, 0.014, 0.006]
tissue:
  material: porcine_skin
  roughness_rms_m: 3e-06
  roughness_length_m: 3e-04
  residual_deformation: 0.05
  mesh:
    fine_spacing_m: 2e-04
    coarse_spacing_m: 0.001
    top_spacing_m: 5e-05
    growth: 1.3
wound:
  shape: v
  width_m: 0.0035
  depth_m: 0.002
  length_m: 0.012
  offset_m: 0.0
  perturbation: 0.15
  notch_floor: 0.4
materials:
  phantom:
    youngs_modulus_pa: 1e+05
    poisson_ratio: 0.49
    relaxation_time_s: 0.5
    friction_n_per_m: 20.0
    puncture_force_n: 0.08
    group_index: 1.41
    attenuation_per_m: 600.0
    backscatter: 1.0
  porcine_skin:
    epidermis_thickness_m: 8e-05
    epidermis_youngs_modulus_pa: 1500000.0
    dermis_youngs_modulus_pa: 150000.0
    poisson_ratio: 0.48
    relaxation_time_s: 1.0
    friction_n_per_m: 40.0
    puncture_force_n: 0.3
    group_index: 1.4
    epidermis_attenuation_per_m: 3000.0
    dermis_attenuation_per_m: 2000.0
    epidermis_backscatter: 1.5
    dermis_backscatter: 1.0
errors:
  grasp: true
  repeatability: true
  tissue_deformation: true
calibration:
  views: 9
  view_spread_rad: 0.3
  rough_turn_rad: 0.15
collision:
  padding_m: 0.0
  path_resolution_m: 2e-04
  allow_needle_in_tissue: false
ik:
  max_iterations: 60
  max_restarts: 8
  position_tolerance_m: 1e-10
  rotation_tolerance_rad: 1e-10
  rotation_weight_m: 0.1
  restart_spread_rad: 0.5
  restart_seed: 1
  wrist_flip: true
