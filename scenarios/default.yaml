# The default bench: IRB 120 on the table, the OCT scanner looking down at a
# 14 × 14 × 6 mm tissue block, the needle grasped at its nominal place.
# Every key not given here takes its default (see `octsuture check-scenario
# --list-keys`, or `--print` for the fully resolved scenario).
# Lengths in m, angles in rad.
name: default
seed: 1
backend: sim

robot:
  urdf: models/irb120/irb120_suturing.urdf
  X_LW: {xyz_m: [0.0, 0.0, 0.0], rpy_rad: [0.0, 0.0, 0.0]}   # robot base on the bench
  repeatability_m: 1.0e-5        # ABB IRB 120 data sheet: 0.01 mm pose repeatability
  accuracy:                      # the true arm off the URDF (errors.robot_accuracy): half-widths per joint, uniform
    # of a size that puts the flange off by a median 0.14 mm, at most about 0.5 mm: the order
    # measured on a non-calibrated ABB six-axis arm (IRB 1600: position accuracy better than
    # 0.65 mm, rotation at worst 2.8 mrad; Slamani, Nubiola & Bonev, Industrial Robot 39:57, 2012)
    origin_shift_m: 5.0e-5
    zero_offset_rad: 3.0e-4
    axis_tilt_rad: 3.0e-4
  servo:                         # the controller following the stream (errors.servo_tracking): scenario choices of the
    latency_s: 0.02              # order of the tens of ms an externally guided IRB controller takes (EGM: 4 ms references)
    filter_time_s: 0.01

needle:                          # taper point, half circle, 4-0 (paper §III)
  arc_length_m: 0.013
  width_m: 0.000448
  tip_length_m: 0.001
needle_manufacture:              # the true needle off the model (errors.needle_manufacture), uniform half-widths:
  radius_fraction: 0.02          # scenario choices of the order of a bent wire's forming tolerance
  arc_length_fraction: 0.02      # (no published figure for 4-0 needles)
needle_load:                     # the needle under the tissue's load (errors.needle_load)
  youngs_modulus_pa: 2.0e11      # stainless steel, as suture needles' alloys (193–200 GPa)
  grip_torque_n_m: 5.0e-3        # scenario choice: of the order of 0.3 friction × 20 N clamping × 1 mm

grasp:
  arc_position_m: 0.010          # grasped 10 mm behind the tip/body interface, clear of the tissue at the stitch's end
  error:                         # every trial grasps elsewhere (uniform half-widths)
    arc_position_m: 0.001
    tilt_rad: 0.17453292519943295   # 10°

oct:
  # volume origin (voxel 0,0,0) on the bench; y_O points down into the tissue
  X_LO: {xyz_m: [0.295, 0.115, 0.205], rpy_rad: [-1.5707963267948966, 0.0, 0.0]}
  field_of_view_m: [0.010, 0.00715, 0.010]   # B-scan, depth, C-scan (paper §V)
  samples: [800, 1327, 725]
  placement_error: {position_m: 0.002, angle_rad: 0.08726646259971647}   # ±2 mm, ±5°
  sweep:
    centre_wavelength_m: 1.06e-6   # paper §V: 100 kHz swept source at 1060 nm
    k_samples: 2688                # 1344 depth bins of 5.39 µm (7.15 mm / 1327), 1327 kept; 2688 = 2⁷·3·7 for a fast FFT
    source_fwhm_m: 4.8e-8          # scenario choice: ≈ 10 µm axial resolution in air, inside the ≈ 104 nm sweep the pixel implies
    rolloff_6db_m: 0.004           # scenario choice: of the order of 1060 nm swept sources' 6 dB roll-off depths
  optics:                          # the scan's geometry (errors.scanner_geometry)
    fan_pivot_m: 0.26              # f²/δ: a 36 mm scan lens (Thorlabs LSM03) with the mirror 5 mm off its back focal plane
  galvo:
    nonlinearity: 1.0e-3           # 0.1 % of the field at its edge: the 99.9 % linearity of closed-loop galvanometer data sheets
    axis_skew_rad: 1.0e-3          # scenario choice: no published figure for a scan head's mounting

scene:
  tissue_block: {center_m: [0.30, 0.12, 0.1995], rpy_rad: [0.0, 0.0, 0.0], size_m: [0.014, 0.014, 0.006]}

tissue:
  material: phantom              # phantom | porcine_skin
  roughness_rms_m: 3.0e-6        # scenario choice: a moulded silicone surface
  roughness_length_m: 3.0e-4
  residual_deformation: 0.05     # scenario choice: 5 % of the deformation stays after pull-through
  mesh: {fine_spacing_m: 2.0e-4, coarse_spacing_m: 1.0e-3, top_spacing_m: 5.0e-5, growth: 1.3}
  settling: {sink_m: 3.0e-5, shift_m: 1.0e-5}   # after the wound scan (errors.tissue_settling): scenario choices

wound:                           # paper §V: width 2.493–5.110 mm, depth 1.188–3.082 mm
  shape: v                       # v | u | notch | random
  width_m: 0.0035
  depth_m: 0.002
  length_m: 0.012
  offset_m: 0.0
  variation: {centre_m: 5.0e-5, width_fraction: 0.05, wavelength_m: 2.0e-3}   # along it (errors.wound_variation): scenario choices

materials:
  group_index_error: 0.02        # the tissue's true index about its material's (errors.group_index): scenario choice, of the
                                 # order of the spread of published silicone and skin indices near 1 µm
  phantom:
    # silicone skin phantom: between the 100 % moduli of Ecoflex 00-50 (83 kPa)
    # and Dragon Skin 10 (152 kPa), Smooth-On technical bulletins
    youngs_modulus_pa: 1.0e5
    poisson_ratio: 0.49          # silicone elastomers are nearly incompressible
    relaxation_time_s: 0.5       # scenario choice
    # needle friction per inserted length and puncture force: scenario choices of the
    # order of needle-insertion force models (Okamura, Simone & O'Leary, IEEE TBME 51:1707, 2004)
    friction_n_per_m: 20.0
    puncture_force_n: 0.08
    group_index: 1.41            # PDMS refractive index ≈ 1.41 (Sylgard 184 data sheet)
    attenuation_per_m: 600.0     # scenario choice: a lightly scattering phantom
    backscatter: 1.0
  porcine_skin:
    # epidermis 1–2 MPa in indentation (Geerligs et al., J. Biomech. 44:1176, 2011);
    # dermis of order 0.1 MPa at small strain, within the tens to hundreds of kPa that
    # skin indentation studies report (e.g. Pailler-Mattei et al., Med. Eng. Phys. 30:599, 2008)
    epidermis_thickness_m: 8.0e-5   # tens of µm to ~0.1 mm in pig skin (Wei et al., Sci. Rep. 7:15885, 2017)
    epidermis_youngs_modulus_pa: 1.5e6
    dermis_youngs_modulus_pa: 1.5e5
    poisson_ratio: 0.48
    relaxation_time_s: 1.0       # scenario choice
    friction_n_per_m: 40.0       # scenario choice, as for the phantom (Okamura et al. 2004)
    puncture_force_n: 0.3        # scenario choice: skin needs more than the phantom
    group_index: 1.40            # skin ≈ 1.4 (Tearney et al., Opt. Lett. 20:2258, 1995)
    epidermis_attenuation_per_m: 3000.0   # scenario choices of the order of OCT attenuation in skin
    dermis_attenuation_per_m: 2000.0
    epidermis_backscatter: 1.5
    dermis_backscatter: 1.0

errors:                          # each error source on its own (docs/design.md, "Belief and truth")
  grasp: true
  repeatability: true
  tissue_deformation: true
  robot_accuracy: true           # the true arm's kinematics off the URDF's (robot.accuracy)
  servo_tracking: true           # the arm follows its path late and filtered (robot.servo)
  scanner_geometry: true         # the scan a fan, the galvanometers off their raster (oct.optics, oct.galvo)
  group_index: true              # the tissue's true index off its material's (materials.group_index_error)
  needle_manufacture: true       # the true needle's radius and length off the model's (needle_manufacture)
  needle_load: true              # the needle bends under the tissue's load and turns in the jaws (needle_load)
  tissue_settling: true          # the block settles between the wound scan and the insertion (tissue.settling)
  wound_variation: true          # the wound's walls vary along it (wound.variation)

collision:
  arm_padding_m: 0.5e-3          # the planner's margin for the arm's accuracy: the jaws land up to 0.46 mm off (2,000 draws)
