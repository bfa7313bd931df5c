cmake_minimum_required(VERSION 3.20)
project(octsuture VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(OCTSUTURE_BUILD_TESTS "Build the unit and integration tests" ON)
option(OCTSUTURE_BUILD_BENCHMARKS "Build the Google Benchmark executables" ON)
option(OCTSUTURE_WERROR "Treat compiler warnings as errors" OFF)
# libFuzzer targets for the readers (clang, with the whole build's flags
# carrying -fsanitize=fuzzer-no-link,address,undefined: scripts/fuzz.sh)
option(OCTSUTURE_FUZZ "Build the libFuzzer targets (clang only)" OFF)

set(OCTSUTURE_WARNINGS -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion)
if(OCTSUTURE_WERROR)
  list(APPEND OCTSUTURE_WARNINGS -Werror)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(PkgConfig REQUIRED)
pkg_check_modules(URDFDOM REQUIRED IMPORTED_TARGET urdfdom)
find_package(yaml-cpp REQUIRED)
find_package(mujoco REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(Threads REQUIRED)
pkg_check_modules(FFTW3F REQUIRED IMPORTED_TARGET fftw3f)
find_package(PNG REQUIRED)
find_package(Ceres 2.1 REQUIRED)
find_package(Protobuf 3 REQUIRED)

# Source directory baked into the binaries so that the default paths of the
# models and scenarios resolve from any working directory.
set(OCTSUTURE_SOURCE_DIR "${CMAKE_CURRENT_SOURCE_DIR}")

# ---- core: geometry, robot, needle, collision, scenario (no MuJoCo, no hardware)
add_library(octsuture_core
  src/kinematics/se3.cc
  src/kinematics/robot_model.cc
  src/kinematics/ik.cc
  src/kinematics/collision.cc
  src/kinematics/needle.cc
  src/kinematics/workcell.cc
  src/common/scenario.cc
  src/common/yaml_file.cc
  src/common/campaign.cc
  src/common/progress.cc
  src/common/output_file.cc
  src/oct/oct_processor.cc
  src/oct/oct_io.cc
  src/oct/picture.cc
)
target_include_directories(octsuture_core PUBLIC include)
# float selects in the OCT's inner loops vectorise only without trapping-math
set_source_files_properties(src/oct/oct_processor.cc sim/oct_sim.cc PROPERTIES COMPILE_OPTIONS "-fno-trapping-math")
target_link_libraries(octsuture_core PUBLIC Eigen3::Eigen Threads::Threads
                      PRIVATE PkgConfig::URDFDOM yaml-cpp PkgConfig::FFTW3F PNG::PNG nlohmann_json::nlohmann_json)
target_compile_options(octsuture_core PRIVATE ${OCTSUTURE_WARNINGS})
target_compile_definitions(octsuture_core PRIVATE OCTSUTURE_SOURCE_DIR="${OCTSUTURE_SOURCE_DIR}")

# ---- calibration: robot–OCT–needle calibration (Ceres).  A library of its
# own: Debian's libceres links ATLAS's libf77blas, whose BLAS symbols would
# take the place of OpenBLAS's under CHOLMOD in any binary linked with it
# before the tissue FEM's libraries (the FEM's numbers and speed change).
# OpenCV from Debian's split packages (libopencv-calib3d-dev has no CMake
# or pkg-config file of its own)
find_path(OPENCV_INCLUDE_DIR opencv2/calib3d.hpp PATH_SUFFIXES opencv4 REQUIRED)
find_library(OPENCV_CORE_LIBRARY opencv_core REQUIRED)
find_library(OPENCV_CALIB3D_LIBRARY opencv_calib3d REQUIRED)
find_library(OPENCV_IMGPROC_LIBRARY opencv_imgproc REQUIRED)
# PCL (outlier removal, ICP): only the needle perception's two sources see
# its headers (each costs about 1 GB of compiler memory).  Found by hand:
# Debian's PCLConfig.cmake drags in all of VTK, whose MPI target is broken
# without the MPI development packages, and we use none of VTK.
find_path(PCL_INCLUDE_DIR pcl/registration/icp.h PATH_SUFFIXES pcl-1.13 REQUIRED)
set(PCL_LIBRARIES)
foreach(c registration filters search kdtree common)
  find_library(PCL_${c}_LIBRARY pcl_${c} REQUIRED)
  list(APPEND PCL_LIBRARIES ${PCL_${c}_LIBRARY})
endforeach()
find_library(FLANN_CPP_LIBRARY flann_cpp REQUIRED)
# (FLANN's headers call LZ4 inline; liblz4-dev comes with libflann-dev)
find_library(LZ4_LIBRARY lz4 REQUIRED)
list(APPEND PCL_LIBRARIES ${FLANN_CPP_LIBRARY} ${LZ4_LIBRARY})
find_path(FLANN_INCLUDE_DIR flann/flann.hpp REQUIRED)
add_library(octsuture_calibration src/calibration/calibration.cc src/calibration/calibration_procedure.cc
            src/perception/needle_segmentation.cc src/perception/needle_registration.cc)
# PCL's ICP templates trip GCC 12's -Warray-bounds inside Eigen's SSE loads
set_source_files_properties(src/perception/needle_registration.cc PROPERTIES COMPILE_OPTIONS "-Wno-array-bounds")
target_include_directories(octsuture_calibration SYSTEM PRIVATE ${OPENCV_INCLUDE_DIR} ${PCL_INCLUDE_DIR} ${FLANN_INCLUDE_DIR})
target_link_libraries(octsuture_calibration PUBLIC octsuture_core
                      PRIVATE Ceres::ceres ${OPENCV_CALIB3D_LIBRARY} ${OPENCV_IMGPROC_LIBRARY} ${OPENCV_CORE_LIBRARY}
                              ${PCL_LIBRARIES})
target_compile_options(octsuture_calibration PRIVATE ${OCTSUTURE_WARNINGS})

# ---- procedure: wound analysis, suture planning, grading (OpenCV's image
# filters), and the whole procedure over the Arm and the OctScanner
add_library(octsuture_procedure src/perception/wound_analysis.cc src/perception/suture_grading.cc
            src/procedure/suture_planner.cc src/procedure/suture_path.cc src/procedure/procedure.cc)
target_include_directories(octsuture_procedure SYSTEM PRIVATE ${OPENCV_INCLUDE_DIR})
target_link_libraries(octsuture_procedure PUBLIC octsuture_core octsuture_calibration
                      PRIVATE ${OPENCV_IMGPROC_LIBRARY} ${OPENCV_CORE_LIBRARY})
target_compile_options(octsuture_procedure PRIVATE ${OCTSUTURE_WARNINGS})

# ---- sim: the simulated world (MuJoCo)
find_path(CHOLMOD_INCLUDE_DIR cholmod.h PATH_SUFFIXES suitesparse)
find_library(CHOLMOD_LIBRARY cholmod)
add_library(octsuture_sim
  sim/mujoco_robot.cc
  sim/tissue_mesh.cc
  sim/tissue_fem.cc
  sim/large_alloc.cc
  sim/tissue.cc
  sim/wound.cc
  sim/scene.cc
  sim/render.cc
  sim/truth.cc
  sim/sim_arm.cc
  sim/needle_tissue.cc
  sim/oct_sim.cc
  sim/wound_truth.cc
  sim/needle_load.cc
  sim/world.cc
  sim/insertion.cc
)
# the simulator's headers are included as "sim/…" (the project root)
target_include_directories(octsuture_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
find_library(OSMESA_LIBRARY OSMesa REQUIRED)
target_link_libraries(octsuture_sim PUBLIC octsuture_core mujoco::mujoco PRIVATE ${OSMESA_LIBRARY} PNG::PNG PkgConfig::FFTW3F)
if(CHOLMOD_INCLUDE_DIR AND CHOLMOD_LIBRARY)
  # supernodal Cholesky for the tissue's stiffness; Eigen's own LDLᵀ otherwise
  target_include_directories(octsuture_sim PRIVATE ${CHOLMOD_INCLUDE_DIR})
  # (SuiteSparse_config: CHOLMOD's allocation functions, sim/large_alloc.cc)
  find_library(SUITESPARSECONFIG_LIBRARY suitesparseconfig REQUIRED)
  target_link_libraries(octsuture_sim PRIVATE ${CHOLMOD_LIBRARY} ${SUITESPARSECONFIG_LIBRARY})
  # OpenBLAS named right after CHOLMOD, so that in a binary that also links
  # Ceres (whose Debian build links ATLAS's libf77blas) the BLAS symbols
  # CHOLMOD calls resolve to OpenBLAS
  find_library(OPENBLAS_LIBRARY NAMES openblas libopenblas.so.0 PATHS /usr/lib/x86_64-linux-gnu/openblas-pthread)
  if(OPENBLAS_LIBRARY)
    target_link_libraries(octsuture_sim PRIVATE ${OPENBLAS_LIBRARY})
    target_compile_definitions(octsuture_sim PRIVATE OCTSUTURE_HAVE_OPENBLAS)
  endif()
  target_compile_definitions(octsuture_sim PRIVATE OCTSUTURE_HAVE_CHOLMOD)
endif()
target_compile_options(octsuture_sim PRIVATE ${OCTSUTURE_WARNINGS})

# ---- trial: one whole trial in the simulated world (calibration, wound
# analysis, planning, execution, grading); octsuture_sim first: OpenBLAS
# (CHOLMOD's) ahead of Ceres' ATLAS BLAS
add_library(octsuture_trial sim/trial.cc sim/simulated_bench.cc)
target_link_libraries(octsuture_trial PUBLIC octsuture_sim octsuture_calibration octsuture_procedure octsuture_hil)
target_compile_options(octsuture_trial PRIVATE ${OCTSUTURE_WARNINGS})

# ---- hil: real hardware links
# EGM's messages (hil/egm.proto), compiled with Debian's protobuf; the
# generated classes are private to the hil library
add_library(octsuture_egm_proto STATIC hil/egm.proto)
protobuf_generate(TARGET octsuture_egm_proto LANGUAGE cpp)
target_include_directories(octsuture_egm_proto SYSTEM PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
target_link_libraries(octsuture_egm_proto PUBLIC protobuf::libprotobuf)
set_target_properties(octsuture_egm_proto PROPERTIES POSITION_INDEPENDENT_CODE ON)
# the wire (EGM's units and messages, UDP) and the digitizer path, each a
# small library of its own, so that their tests (the sanitized fast tests
# among them) build without the rest of the bench
add_library(octsuture_egm hil/egm_stream.cc hil/egm_codec.cc hil/udp.cc)
target_include_directories(octsuture_egm PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(octsuture_egm PUBLIC octsuture_core PRIVATE octsuture_egm_proto)
target_compile_options(octsuture_egm PRIVATE ${OCTSUTURE_WARNINGS})
add_library(octsuture_digitizer hil/digitizer.cc)
target_include_directories(octsuture_digitizer PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(octsuture_digitizer PUBLIC octsuture_core)
target_compile_options(octsuture_digitizer PRIVATE ${OCTSUTURE_WARNINGS})
add_library(octsuture_hil
  hil/cycle_log.cc
  hil/safety_supervisor.cc
  hil/egm_arm.cc
  hil/fake_egm.cc
  hil/plant_wire.cc
  hil/bench.cc
)
target_include_directories(octsuture_hil PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
# AlazarTech's ATS-SDK, where installed: the bench's digitizer on its board
find_path(OCTSUTURE_ATS_INCLUDE_DIR AlazarApi.h PATHS /usr/local/AlazarTech/include /opt/AlazarTech/include)
find_library(OCTSUTURE_ATS_LIBRARY ATSApi PATHS /usr/local/AlazarTech/lib /opt/AlazarTech/lib)
if(OCTSUTURE_ATS_INCLUDE_DIR AND OCTSUTURE_ATS_LIBRARY)
  message(STATUS "ATS-SDK found: the AlazarTech digitizer is built (${OCTSUTURE_ATS_INCLUDE_DIR})")
  target_sources(octsuture_hil PRIVATE hil/alazar_digitizer.cc)
  target_include_directories(octsuture_hil PRIVATE ${OCTSUTURE_ATS_INCLUDE_DIR})
  target_link_libraries(octsuture_hil PRIVATE ${OCTSUTURE_ATS_LIBRARY})
  target_compile_definitions(octsuture_hil PUBLIC OCTSUTURE_HAVE_ATS=1)
else()
  message(STATUS "ATS-SDK not found (AlazarApi.h, libATSApi): the AlazarTech digitizer is left out; its test builds it against a stand-in")
endif()
target_link_libraries(octsuture_hil PUBLIC octsuture_core octsuture_egm octsuture_digitizer)
target_compile_options(octsuture_hil PRIVATE ${OCTSUTURE_WARNINGS})

# ---- the commit the tool was built from, for every result's provenance
set(OCTSUTURE_VERSION_HEADER "${CMAKE_BINARY_DIR}/generated/octsuture_version.h")
add_custom_target(octsuture_version
  COMMAND ${CMAKE_COMMAND} -DSRC=${CMAKE_CURRENT_SOURCE_DIR} -DOUT=${OCTSUTURE_VERSION_HEADER}
          -P ${CMAKE_CURRENT_SOURCE_DIR}/cmake/version.cmake
  BYPRODUCTS ${OCTSUTURE_VERSION_HEADER}
  COMMENT "recording the source commit")

# ---- the command-line tool
add_executable(octsuture
  src/cli/main.cc
  src/cli/cmd_check_scenario.cc
  src/cli/cmd_ik.cc
  src/cli/cmd_needle_model.cc
  src/cli/cmd_render.cc
  src/cli/cmd_insertions.cc
  src/cli/cmd_scan.cc
  src/cli/cmd_calibrate.cc
  src/cli/cmd_wound_analysis.cc
  src/cli/cmd_run.cc
  src/cli/cmd_grading.cc
  src/cli/cmd_regrade.cc
  src/cli/cmd_replan.cc
  src/cli/grading_picture.cc
  src/cli/campaign_folder.cc
  src/cli/campaign_tables.cc
  src/cli/cmd_campaign.cc
  src/cli/cmd_egm.cc
  src/cli/cmd_move.cc
  src/cli/trial_records.cc
)
# octsuture_sim before octsuture_calibration: OpenBLAS (CHOLMOD's) ahead of Ceres' ATLAS BLAS
target_link_libraries(octsuture PRIVATE octsuture_core octsuture_sim octsuture_trial octsuture_hil octsuture_calibration octsuture_procedure CLI11::CLI11 nlohmann_json::nlohmann_json)
target_compile_options(octsuture PRIVATE ${OCTSUTURE_WARNINGS})
target_compile_definitions(octsuture PRIVATE OCTSUTURE_SOURCE_DIR="${OCTSUTURE_SOURCE_DIR}")
add_dependencies(octsuture octsuture_version)
target_include_directories(octsuture PRIVATE ${CMAKE_BINARY_DIR}/generated)

if(OCTSUTURE_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

if(OCTSUTURE_FUZZ)
  foreach(reader scenario campaign urdf octraw nrrd)
    add_executable(fuzz_${reader} fuzz/fuzz_${reader}.cc)
    target_link_libraries(fuzz_${reader} PRIVATE octsuture_core)
    target_compile_options(fuzz_${reader} PRIVATE -fsanitize=fuzzer)
    target_link_options(fuzz_${reader} PRIVATE -fsanitize=fuzzer)
    set_target_properties(fuzz_${reader} PROPERTIES RUNTIME_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}/fuzz")
  endforeach()
  # what comes in over the network: EGM's datagrams and the plant's wire (not the rest of the bench)
  add_executable(fuzz_network fuzz/fuzz_network.cc hil/plant_wire.cc)
  target_link_libraries(fuzz_network PRIVATE octsuture_egm)
  target_compile_options(fuzz_network PRIVATE -fsanitize=fuzzer)
  target_link_options(fuzz_network PRIVATE -fsanitize=fuzzer)
  set_target_properties(fuzz_network PROPERTIES RUNTIME_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}/fuzz")
endif()

if(OCTSUTURE_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  find_package(orocos_kdl REQUIRED)
  function(octsuture_benchmark name)
    add_executable(${name} ${ARGN})
    target_link_libraries(${name} PRIVATE octsuture_core benchmark::benchmark Threads::Threads)
    target_compile_options(${name} PRIVATE ${OCTSUTURE_WARNINGS})
    set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}/bench")
  endfunction()
  octsuture_benchmark(se3_benchmark bench/se3_benchmark.cc)
  octsuture_benchmark(ik_benchmark bench/ik_benchmark.cc)
  target_link_libraries(ik_benchmark PRIVATE ${orocos_kdl_LIBRARIES} PkgConfig::URDFDOM)
  target_include_directories(ik_benchmark PRIVATE ${orocos_kdl_INCLUDE_DIRS})
  octsuture_benchmark(collision_benchmark bench/collision_benchmark.cc)
  octsuture_benchmark(insertion_benchmark bench/insertion_benchmark.cc)
  target_link_libraries(insertion_benchmark PRIVATE octsuture_sim)
  octsuture_benchmark(oct_benchmark bench/oct_benchmark.cc)
  target_link_libraries(oct_benchmark PRIVATE octsuture_sim)
  octsuture_benchmark(perception_benchmark bench/perception_benchmark.cc)
  target_link_libraries(perception_benchmark PRIVATE octsuture_sim octsuture_calibration)
  octsuture_benchmark(procedure_benchmark bench/procedure_benchmark.cc)
  target_link_libraries(procedure_benchmark PRIVATE octsuture_sim octsuture_procedure)
  octsuture_benchmark(trial_benchmark bench/trial_benchmark.cc)
  target_link_libraries(trial_benchmark PRIVATE octsuture_trial)
  target_compile_definitions(trial_benchmark PRIVATE OCTSUTURE_SOURCE_DIR="${OCTSUTURE_SOURCE_DIR}")
  octsuture_benchmark(egm_benchmark bench/egm_benchmark.cc)
  target_link_libraries(egm_benchmark PRIVATE octsuture_hil)
  target_include_directories(egm_benchmark PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/tests)  # count_allocations.h
endif()
