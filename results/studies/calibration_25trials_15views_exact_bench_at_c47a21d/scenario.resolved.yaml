# Resolved scenario: every key, defaults included.
# Made by: octsuture calibrate /work/main/scenarios/default.yaml --trials 25 --views 15 --set errors.robot_accuracy=false --set errors.servo_tracking=false --set errors.scanner_geometry=false --set errors.group_index=false --set errors.needle_manufacture=false --set errors.needle_load=false --set errors.tissue_settling=false --set errors.wound_variation=false --out /work/main/results/studies/calibration_25trials_15views_exact_bench_at_c47a21d --force
# From commit: 663603d189a9094ca395102768c1f14391b5fd7a-dirty
# At: 2026-12-25 16:02:08 UTC

name: default
seed: 1
backend: sim
robot:
  urdf: models/irb120/irb120_suturing.urdf
  X_LW:
    xyz_m: [0.0, 0.0, 0.0]
    rpy_rad: [0.0, 0.0, 0.0]
  q_home_rad: [-0.347018448, 0.755048451, 0.612280613, -1.91120174, -1.63957237, -2.22496722]
  repeatability_m: 1e-05
  accuracy:
    origin_shift_m: 5e-05
    zero_offset_rad: 3e-04
    axis_tilt_rad: 3e-04
  servo:
    latency_s: 0.02
    filter_time_s: 0.01
needle:
  arc_length_m: 0.013
  width_m: 0.000448
  tip_length_m: 0.001
  cloud_spacing_m: 4e-05
needle_manufacture:
  radius_fraction: 0.02
  arc_length_fraction: 0.02
needle_load:
  youngs_modulus_pa: 2e+11
  grip_torque_n_m: 0.005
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
    fan_pivot_m: 0.26
    beam_start_m: 0.03
    numerical_aperture: 0.05
    metal_reflectance: 0.6
    metal_diffuse: 0.001
    surface_reflectance: 1e-04
    backscatter_per_m: 0.1
    suture_reflectance: 2e-04
    suture_attenuation_per_m: 20000.0
  galvo:
    nonlinearity: 0.001
    axis_skew_rad: 0.001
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
  material: phantom
  roughness_rms_m: 3e-06
  roughness_length_m: 3e-04
  residual_deformation: 0.05
  settling:
    sink_m: 3e-05
    shift_m: 1e-05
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
  variation:
    centre_m: 5e-05
    width_fraction: 0.05
    wavelength_m: 0.002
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
  group_index_error: 0.02
grading:
  group_index:
    phantom: 1.41
    porcine_skin: 1.4
  suture_radius_m: 7.5e-05
  surface_trim_m: 1e-05
  min_depth_below_surface_m: 4e-05
  search_band_m: 3e-04
  context_m: 6e-05
  min_brightness: 120
  min_contrast: 70
  region_half_width_m: 3e-04
  bscan_step_m: 2.5e-05
  exposed_above_guide_m: 1e-04
  min_sin_beam_thread: 0.3
  end_clearance_m: 6e-05
  trim_floor_m: 2.5e-05
  local_fit_m: 0.00075
  end_window_m: 0.00025
  local_reach_m: 3e-04
  min_local_points: 10
  refine_min_offset_m: 1.5e-05
  own_wall_slack_rad: 0.3
  gap_line: true
  gap_line_min_sin_ratio: 0.5
planning:
  plan:
    depth_fraction: 0.8
    depth_step: 0.05
    min_depth_fraction: 0.5
    exit_margin_m: 0.001
    cavity_clearance_m: 1e-04
    rim_margin_widths: 0.6
    floor_tolerance_m: 2.5e-05
    plane_tilt_rad: 0.08726646259971647
    arc_samples: 181
  path:
    step_rad: 0.008726646259971648
    lead_in_rad: 0.2
    overturn_rad: 0.2
    min_past_exit_rad: 0.15
    past_exit_backoff_rad: 0.05
    end_clearance_m: 3e-04
    regrasp_max_m: 0.0015
    regrasp_tail_margin_m: 8e-04
    angular_speed_rad_s: 0.35
wound_analysis:
  search: amal
  amal_exponent: 1.02
  graph_step_ascans: 2
  graph_step_depth: 4
  image_blur_sigma_px: 2.0
  min_edge_weight: 1e-05
  step_window_depth_m: 9e-05
  step_window_lateral_m: 7.5e-05
  peak_search_px: 6
  gradient_saturation: 0.5
  level_band_m: 3e-05
  smooth_sigma_px: 8.0
  start_threshold: -1.5
  end_threshold: 1.5
  refine_rims: true
  rim_drop_m: 2e-05
  rim_fit_depth_m: 1e-04
  deep_sigma_px: 1.5
  min_wound_depth_m: 0.00015
errors:
  grasp: true
  repeatability: true
  tissue_deformation: true
  servo_tracking: false
  robot_accuracy: false
  needle_manufacture: false
  needle_load: false
  tissue_settling: false
  wound_variation: false
  group_index: false
  scanner_geometry: false
calibration:
  enabled: true
  views: 9
  rough_turn_rad: 0.15
  rough_shift_m: 5e-04
  view_rpy_rad: [-0.5, 0.0, -0.6]
  view_spread_rad: 0.3
  view_candidates: 16
  min_tip_angle_rad: 0.55
  fov_margin_m: 0.0015
  top_margin_m: 5e-04
  bottom_margin_m: 5e-04
  max_attempts: 1000
  speed_fraction: 0.5
  needle_clearance_m: 2e-04
  head_clearance_m: 0.001
  grasp_tilt_uncertainty_rad: 0.17453292519943295
  grasp_arc_uncertainty_m: 0.001
  centre_clearance_m: 0.0015
  cut_off_depth_m: 2e-05
  lower_step_m: 4e-04
  region_margin_m: 0.001
  region_margin_min_m: 3e-04
  region_error_factor: 2.0
  region_line_edge_fraction: 0.0
  first_jog_step_m: 2.5e-05
  segmentation:
    mip_threshold: 160
    voxel_threshold: 140
    driver_min_width_m: 8e-04
    driver_margin_m: 3e-04
    min_component_area_m2: 2.5e-07
    line_min_length_m: 0.0015
    line_edge_margin_m: 0.001
    saturated_ascan_depth_m: 0.00015
    min_depth_m: 3e-04
    leaf_m: 2e-05
    outlier_neighbours: 16
    outlier_stddev: 2.0
    isolated_radius_m: 8e-05
    isolated_min_neighbours: 8
  icp:
    coarse_correspondence_m: 5e-04
    fine_correspondence_m: 8e-05
    max_iterations: 30
    tip_region_m: 0.0015
    tip_weight: 8.0
    max_points: 1000
    min_points: 150
    min_tip_points: 10
    tip_settle_m: 5e-06
    inlier_distance_m: 5e-05
    max_inlier_rms_m: 3.5e-05
    min_inlier_fraction: 0.8
  solver:
    max_iterations: 200
    rotation_length_m: 0.00414
    robust_scale_m: 0.0
collision:
  padding_m: 0.0
  arm_padding_m: 5e-04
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
  joint_margin_rad: 0.035
hil:
  world: none
  yes: false
  egm:
    host: 0.0.0.0
    port: 6510
    connect_timeout_s: 10.0
    start_tolerance_rad: 0.01
    rest_speed_rad_s: 0.001
    settle_s: 0.1
    settle_timeout_s: 2.0
    realtime_priority: 40
    fake: process
    world_port: 0
    fake_latency_cycles: 0
    fake_filter_s: 0.0
  safety:
    joint_margin_rad: 0.035
    speed_fraction: 1.0
    max_accel_rad_s2: 40.0
    max_tracking_error_rad: 0.05
    tracking_lag_cycles: 10
    watchdog_s: 0.04
    tip_box_half_m: [0.1, 0.1, 0.1]
  digitizer:
    board: alazar
    system_id: 1
    board_id: 1
    trigger_level: 160
    buffer_timeout_s: 2.0
    posted_buffers: 4
    replay: none
  galvo:
    margin_m: 0.005
