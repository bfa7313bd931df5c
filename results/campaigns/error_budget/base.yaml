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

needle:                          # taper point, half circle, 4-0 (paper §III)
  arc_length_m: 0.013
  width_m: 0.000448
  tip_length_m: 0.001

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

scene:
  tissue_block: {center_m: [0.30, 0.12, 0.1995], rpy_rad: [0.0, 0.0, 0.0], size_m: [0.014, 0.014, 0.006]}

tissue:
  material: phantom              # phantom | porcine_skin
  roughness_rms_m: 3.0e-6        # scenario choice: a moulded silicone surface
  roughness_length_m: 3.0e-4
  residual_deformation: 0.05     # scenario choice: 5 % of the deformation stays after pull-through
  mesh: {fine_spacing_m: 2.0e-4, coarse_spacing_m: 1.0e-3, top_spacing_m: 5.0e-5, growth: 1.3}

wound:                           # paper §V: width 2.493–5.110 mm, depth 1.188–3.082 mm
  shape: v                       # v | u | notch | random
  width_m: 0.0035
  depth_m: 0.002
  length_m: 0.012
  offset_m: 0.0

materials:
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

errors:                          # each error source on its own (docs/design.md §4)
  grasp: true
  repeatability: true
  tissue_deformation: true
