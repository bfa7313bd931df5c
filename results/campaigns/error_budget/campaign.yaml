# The error budget: what each error source of the simulated bench adds to
# the suture's true error, and whether residual calibration error and tissue
# deformation dominate, as the paper (Tian et al., ICRA 2020, §III-E)
# concludes. Every source off (none), every source on (all), each source
# alone (only_X) and each taken out of all (without_X), both materials, 25
# trials a cell at full resolution over random wounds; the scanner's
# placement error (±2 mm, ±5°) is in every cell, as the scanner is set up
# anew for each trial. Trial i of every variant of a material draws the
# same wound, grasp, placement and errors (common_seeds), so that the
# variants differ by their sources alone. Every magnitude is set here, so that the cells do not
# depend on the scenario's defaults; each is the one the scenario documents
# (octsuture check-scenario --list-keys, and the README's simulated world).
# Regenerate with
#   octsuture campaign run campaigns/error_budget.yaml --jobs 2
#   octsuture campaign merge results/campaigns/error_budget
#   octsuture campaign report results/campaigns/error_budget
# (tables/error_budget.{md,csv} and the report's "Error budget").
name: error_budget
base: ../scenarios/default.yaml
seed: 83311                        # a seed no study used before
trials_per_cell: 25
set:
  grasp.error.arc_position_m: 1.0e-3
  grasp.error.tilt_rad: 0.17453292519943295      # ±10°
  robot.repeatability_m: 1.0e-5                  # IRB 120 data sheet
  robot.accuracy.origin_shift_m: 50.0e-6
  robot.accuracy.zero_offset_rad: 0.3e-3
  robot.accuracy.axis_tilt_rad: 0.3e-3
  collision.arm_padding_m: 0.5e-3                # the planner's margin for that: the jaws land up to 0.46 mm off (2,000 draws)
  robot.servo.latency_s: 0.02
  robot.servo.filter_time_s: 0.01
  oct.optics.fan_pivot_m: 0.26
  oct.galvo.nonlinearity: 1.0e-3
  oct.galvo.axis_skew_rad: 1.0e-3
  materials.group_index_error: 0.02
  needle_manufacture.radius_fraction: 0.02
  needle_manufacture.arc_length_fraction: 0.02
  needle_load.youngs_modulus_pa: 200.0e9
  needle_load.grip_torque_n_m: 5.0e-3
  tissue.settling.sink_m: 30.0e-6
  tissue.settling.shift_m: 10.0e-6
  wound.variation.centre_m: 50.0e-6
  wound.variation.width_fraction: 0.05
  wound.variation.wavelength_m: 2.0e-3
axes:                              # crossed, the first slowest
  tissue.material: [phantom, porcine_skin]
  sources:                         # a named axis: each variant sets every switch
    none:
      {errors.grasp: false, errors.repeatability: false, errors.tissue_deformation: false, errors.robot_accuracy: false, errors.servo_tracking: false, errors.scanner_geometry: false, errors.group_index: false, errors.needle_manufacture: false, errors.needle_load: false, errors.tissue_settling: false, errors.wound_variation: false}
    all:
      {errors.grasp: true, errors.repeatability: true, errors.tissue_deformation: true, errors.robot_accuracy: true, errors.servo_tracking: true, errors.scanner_geometry: true, errors.group_index: true, errors.needle_manufacture: true, errors.needle_load: true, errors.tissue_settling: true, errors.wound_variation: true}
    only_grasp:
      {errors.grasp: true, errors.repeatability: false, errors.tissue_deformation: false, errors.robot_accuracy: false, errors.servo_tracking: false, errors.scanner_geometry: false, errors.group_index: false, errors.needle_manufacture: false, errors.needle_load: false, errors.tissue_settling: false, errors.wound_variation: false}
    only_repeatability:
      {errors.grasp: false, errors.repeatability: true, errors.tissue_deformation: false, errors.robot_accuracy: false, errors.servo_tracking: false, errors.scanner_geometry: false, errors.group_index: false, errors.needle_manufacture: false, errors.needle_load: false, errors.tissue_settling: false, errors.wound_variation: false}
    only_tissue_deformation:
      {errors.grasp: false, errors.repeatability: false, errors.tissue_deformation: true, errors.robot_accuracy: false, errors.servo_tracking: false, errors.scanner_geometry: false, errors.group_index: false, errors.needle_manufacture: false, errors.needle_load: false, errors.tissue_settling: false, errors.wound_variation: false}
    only_robot_accuracy:
      {errors.grasp: false, errors.repeatability: false, errors.tissue_deformation: false, errors.robot_accuracy: true, errors.servo_tracking: false, errors.scanner_geometry: false, errors.group_index: false, errors.needle_manufacture: false, errors.needle_load: false, errors.tissue_settling: false, errors.wound_variation: false}
    only_servo_tracking:
      {errors.grasp: false, errors.repeatability: false, errors.tissue_deformation: false, errors.robot_accuracy: false, errors.servo_tracking: true, errors.scanner_geometry: false, errors.group_index: false, errors.needle_manufacture: false, errors.needle_load: false, errors.tissue_settling: false, errors.wound_variation: false}
    only_scanner_geometry:
      {errors.grasp: false, errors.repeatability: false, errors.tissue_deformation: false, errors.robot_accuracy: false, errors.servo_tracking: false, errors.scanner_geometry: true, errors.group_index: false, errors.needle_manufacture: false, errors.needle_load: false, errors.tissue_settling: false, errors.wound_variation: false}
    only_group_index:
      {errors.grasp: false, errors.repeatability: false, errors.tissue_deformation: false, errors.robot_accuracy: false, errors.servo_tracking: false, errors.scanner_geometry: false, errors.group_index: true, errors.needle_manufacture: false, errors.needle_load: false, errors.tissue_settling: false, errors.wound_variation: false}
    only_needle_manufacture:
      {errors.grasp: false, errors.repeatability: false, errors.tissue_deformation: false, errors.robot_accuracy: false, errors.servo_tracking: false, errors.scanner_geometry: false, errors.group_index: false, errors.needle_manufacture: true, errors.needle_load: false, errors.tissue_settling: false, errors.wound_variation: false}
    only_needle_load:
      {errors.grasp: false, errors.repeatability: false, errors.tissue_deformation: false, errors.robot_accuracy: false, errors.servo_tracking: false, errors.scanner_geometry: false, errors.group_index: false, errors.needle_manufacture: false, errors.needle_load: true, errors.tissue_settling: false, errors.wound_variation: false}
    only_tissue_settling:
      {errors.grasp: false, errors.repeatability: false, errors.tissue_deformation: false, errors.robot_accuracy: false, errors.servo_tracking: false, errors.scanner_geometry: false, errors.group_index: false, errors.needle_manufacture: false, errors.needle_load: false, errors.tissue_settling: true, errors.wound_variation: false}
    only_wound_variation:
      {errors.grasp: false, errors.repeatability: false, errors.tissue_deformation: false, errors.robot_accuracy: false, errors.servo_tracking: false, errors.scanner_geometry: false, errors.group_index: false, errors.needle_manufacture: false, errors.needle_load: false, errors.tissue_settling: false, errors.wound_variation: true}
    without_grasp:
      {errors.grasp: false, errors.repeatability: true, errors.tissue_deformation: true, errors.robot_accuracy: true, errors.servo_tracking: true, errors.scanner_geometry: true, errors.group_index: true, errors.needle_manufacture: true, errors.needle_load: true, errors.tissue_settling: true, errors.wound_variation: true}
    without_repeatability:
      {errors.grasp: true, errors.repeatability: false, errors.tissue_deformation: true, errors.robot_accuracy: true, errors.servo_tracking: true, errors.scanner_geometry: true, errors.group_index: true, errors.needle_manufacture: true, errors.needle_load: true, errors.tissue_settling: true, errors.wound_variation: true}
    without_tissue_deformation:
      {errors.grasp: true, errors.repeatability: true, errors.tissue_deformation: false, errors.robot_accuracy: true, errors.servo_tracking: true, errors.scanner_geometry: true, errors.group_index: true, errors.needle_manufacture: true, errors.needle_load: true, errors.tissue_settling: true, errors.wound_variation: true}
    without_robot_accuracy:
      {errors.grasp: true, errors.repeatability: true, errors.tissue_deformation: true, errors.robot_accuracy: false, errors.servo_tracking: true, errors.scanner_geometry: true, errors.group_index: true, errors.needle_manufacture: true, errors.needle_load: true, errors.tissue_settling: true, errors.wound_variation: true}
    without_servo_tracking:
      {errors.grasp: true, errors.repeatability: true, errors.tissue_deformation: true, errors.robot_accuracy: true, errors.servo_tracking: false, errors.scanner_geometry: true, errors.group_index: true, errors.needle_manufacture: true, errors.needle_load: true, errors.tissue_settling: true, errors.wound_variation: true}
    without_scanner_geometry:
      {errors.grasp: true, errors.repeatability: true, errors.tissue_deformation: true, errors.robot_accuracy: true, errors.servo_tracking: true, errors.scanner_geometry: false, errors.group_index: true, errors.needle_manufacture: true, errors.needle_load: true, errors.tissue_settling: true, errors.wound_variation: true}
    without_group_index:
      {errors.grasp: true, errors.repeatability: true, errors.tissue_deformation: true, errors.robot_accuracy: true, errors.servo_tracking: true, errors.scanner_geometry: true, errors.group_index: false, errors.needle_manufacture: true, errors.needle_load: true, errors.tissue_settling: true, errors.wound_variation: true}
    without_needle_manufacture:
      {errors.grasp: true, errors.repeatability: true, errors.tissue_deformation: true, errors.robot_accuracy: true, errors.servo_tracking: true, errors.scanner_geometry: true, errors.group_index: true, errors.needle_manufacture: false, errors.needle_load: true, errors.tissue_settling: true, errors.wound_variation: true}
    without_needle_load:
      {errors.grasp: true, errors.repeatability: true, errors.tissue_deformation: true, errors.robot_accuracy: true, errors.servo_tracking: true, errors.scanner_geometry: true, errors.group_index: true, errors.needle_manufacture: true, errors.needle_load: false, errors.tissue_settling: true, errors.wound_variation: true}
    without_tissue_settling:
      {errors.grasp: true, errors.repeatability: true, errors.tissue_deformation: true, errors.robot_accuracy: true, errors.servo_tracking: true, errors.scanner_geometry: true, errors.group_index: true, errors.needle_manufacture: true, errors.needle_load: true, errors.tissue_settling: false, errors.wound_variation: true}
    without_wound_variation:
      {errors.grasp: true, errors.repeatability: true, errors.tissue_deformation: true, errors.robot_accuracy: true, errors.servo_tracking: true, errors.scanner_geometry: true, errors.group_index: true, errors.needle_manufacture: true, errors.needle_load: true, errors.tissue_settling: true, errors.wound_variation: false}
common_seeds: [sources]            # trial i of every variant: the same wound and the same draws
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
