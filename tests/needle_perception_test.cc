// Needle perception on rendered volumes: the segmented cloud lies on the true
// needle surface, without the saturation lines or the driver's conjugate
// image; ICP recovers the needle's true pose; a volume without a needle is
// refused.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>

#include <gtest/gtest.h>

#include "sim/oct_sim.h"
#include "octsuture/kinematics/ik.h"
#include "octsuture/perception/needle_perception.h"
#include "octsuture/oct/oct.h"
#include "octsuture/kinematics/workcell.h"
#include "sim/world.h"
#include "test_util.h"

namespace octsuture::sim {
namespace {

constexpr double kOnSurface_m = 50e-6;         // a segmented point "on the needle"
constexpr double kOnSurfaceFraction = 0.95;    // of the cloud, at least
constexpr double kTipError_m = 30e-6;          // ICP's tip against the truth, one view
constexpr double kAngleError_rad = 0.01;
// the driver's conjugate image and the saturation lines lie millimetres off
// the needle's surface: no segmented point may be this far from it
constexpr double kNoArtefact_m = 0.25e-3;

// The bare stage (no tissue imaged), the needle placed by the truth.
struct Bench {
  Scenario s;
  World world;  // the bare stage
  const Workcell& w;
  const TrialTruth& truth;
  Scene& scene;
  static Scenario Make(int ascans, int bscans) {
    Scenario s = octsuture::testing::ExactBench({});
    s.oct.samples.x() = ascans;
    s.oct.samples.z() = bscans;
    return s;
  }
  Bench(int ascans = 400, int bscans = 360)
      : s(Make(ascans, bscans)), world(WithCoarseTissue(s), "(test)", BareStage()), w(world.workcell()),
        truth(world.truth()), scene(world.scene()) {}
  static WorldOptions BareStage() {
    WorldOptions o;
    o.tissue_placed = false;
    return o;
  }
  // places the needle at X_ON (true O); returns the pose reached
  Pose Place(const Pose& X_ON) {
    JointVector q = s.robot.q_home_rad;
    const IkSummary ik = SolveIk(w.robot, w.tool_link, truth.X_EN, truth.X_WO * X_ON, s.robot.q_home_rad, &q, s.ik);
    EXPECT_TRUE(ik.converged) << ik.message;
    scene.SetJointPositions(q);
    return truth.X_WO.inverse() * w.robot.FramePose(q, w.tool_link) * truth.X_EN;
  }
  Volume8 Scan() {
    return ScanVolume(world.scanner(), ScanPattern::Volume(s.oct), ProcessorConfig::FromScenario(s.oct), w.X_WO);
  }
  // the nominal orientation turned by rpy (in O), the tip at (x, z) and the
  // needle's highest point top_m below zero delay
  Pose Desired(double x, double z, double top_m, const Eigen::Vector3d& rpy) const {
    Pose X = Pose::Identity();
    X.linear() = PoseFromXyzRpy(Eigen::Vector3d::Zero(), rpy).linear() * Workcell::NominalR_ON();
    double y_min = INFINITY;
    for (double u = 0.0; u <= s.needle.body_length_m(); u += 0.1e-3) y_min = std::min(y_min, (X.linear() * s.needle.BodyPoint(u)).y());
    const Eigen::Vector3d tip = X.linear() * s.needle.p_NTip();
    X.translation() = Eigen::Vector3d(x - tip.x(), top_m + 0.5 * s.needle.width_m - y_min, z - tip.z());
    return X;
  }
};

struct CloudStats {
  double on_fraction = 0.0;
  double worst_m = 0.0;
  int above_zero_delay_mirror = 0;  // points where only a mirror image could be
};

CloudStats Judge(const NeedleGeometry& g, const Pose& X_ON, const std::vector<Eigen::Vector3d>& cloud) {
  CloudStats st;
  int on = 0;
  for (const Eigen::Vector3d& p : cloud) {
    const double d = std::abs(NeedleSurfaceDistance(g, X_ON.inverse() * p));
    on += d < kOnSurface_m;
    st.worst_m = std::max(st.worst_m, d);
  }
  st.on_fraction = cloud.empty() ? 0.0 : static_cast<double>(on) / static_cast<double>(cloud.size());
  return st;
}

// with OCTSUTURE_TEST_PICTURES=DIR: the stages as PNG, the cloud with each
// point's distance to the true surface
void DebugPictures(const Bench& b, const Volume8& v, const SegmentationResult& seg, const Pose& X_ON) {
  const char* dbg = std::getenv("OCTSUTURE_TEST_PICTURES");
  if (!dbg) return;
  {
    const std::string d = dbg;
    WritePngGray(d + "/mip.png", seg.mip.data(), seg.rows, seg.cols);
    WritePngGray(d + "/binary.png", seg.binary.data(), seg.rows, seg.cols);
    WritePngGray(d + "/clipped.png", seg.clipped.data(), seg.rows, seg.cols);
    WritePngGray(d + "/component.png", seg.component.data(), seg.rows, seg.cols);
    WriteCloudPly(seg.cloud_O, d + "/cloud.ply");
    FILE* f = std::fopen((d + "/cloud_dist.txt").c_str(), "w");
    for (const Eigen::Vector3d& p : seg.cloud_O) {
      const Eigen::Vector3d q = X_ON.inverse() * p;
      std::fprintf(f, "%g %g %g %g  %g %g %g\n", p.x() * 1e3, p.y() * 1e3, p.z() * 1e3,
                   NeedleSurfaceDistance(b.s.needle, q) * 1e6, q.x() * 1e3, q.y() * 1e3, q.z() * 1e3);
    }
    std::fclose(f);
    for (int k = 0; k < 3; ++k) {
      const int bs = v.bscans * (k + 1) / 4;
      WritePngGray(d + "/bscan" + std::to_string(k) + ".png", BscanImage(v, bs).data(), v.depth, v.ascans);
    }
  }
}

TEST(NeedlePerception, SegmentedCloudLiesOnTheNeedle) {
  Bench b;
  const Pose X_ON = b.Place(b.Desired(7.0e-3, 5.0e-3, 0.6e-3, {0.1, -0.15, -0.7}));
  const Volume8 v = b.Scan();
  const SegmentationResult seg = SegmentNeedle(v, SegmentationOptions());
  ASSERT_TRUE(seg.ok) << seg.message;
  DebugPictures(b, v, seg, X_ON);
  const CloudStats st = Judge(b.s.needle, X_ON, seg.cloud_O);
  std::printf("cloud %zu points, %.1f %% within 50 µm, worst %.0f µm; under component %d, lines %d, saturated %d, outliers %d, driver px %d\n",
              seg.cloud_O.size(), 100 * st.on_fraction, st.worst_m * 1e6, seg.voxels_under_component,
              seg.removed_line_voxels, seg.removed_saturated_voxels, seg.removed_outliers, seg.driver_pixels);
  EXPECT_GE(st.on_fraction, kOnSurfaceFraction);
  NeedleRegistration reg(b.s.needle, b.s.needle_cloud_spacing_m);
  // the guess a rough calibration gives: 0.3 mm and 3° off
  Pose guess = X_ON;
  guess.translation() += Eigen::Vector3d(0.2e-3, -0.1e-3, 0.2e-3);
  guess.linear() = Eigen::AngleAxisd(0.05, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix() * guess.linear();
  const IcpResult icp = reg.Register(seg.cloud_O, guess, IcpOptions());
  std::printf("icp %s: %s it %d+%d rms %.1f µm frac %.3f tip pts %d tip res %.1f\n", icp.ok ? "ok" : "FAIL",
              icp.message.c_str(), icp.iterations_plain, icp.iterations_tip, icp.inlier_rms_m * 1e6,
              icp.inlier_fraction, icp.tip_points, icp.tip_residual_m * 1e6);
  const Eigen::Vector3d tip = b.s.needle.p_NTip();
  std::printf("tip error plain %.1f µm, weighted %.1f µm\n", (icp.X_ON_plain * tip - X_ON * tip).norm() * 1e6,
              (icp.X_ON * tip - X_ON * tip).norm() * 1e6);
  ASSERT_TRUE(icp.ok) << icp.message;
  EXPECT_LT((icp.X_ON * tip - X_ON * tip).norm(), kTipError_m);
  EXPECT_LT(RotationError(icp.X_ON, X_ON), kAngleError_rad);
  // from a guess as far off as the nominal grasp and scanner place leave
  // the first view (1.5 mm, 8°), from several starts along the arc
  Pose far = X_ON;
  far.translation() += Eigen::Vector3d(1.0e-3, -0.5e-3, 1.0e-3);
  far.linear() = Eigen::AngleAxisd(0.14, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix() * far.linear();
  const IcpResult multi = reg.RegisterMultiStart(seg.cloud_O, far, {-3e-3, -2e-3, -1e-3, 1e-3, 2e-3, 3e-3}, IcpOptions());
  std::printf("multi-start: %s tip error %.1f µm\n", multi.message.c_str(), (multi.X_ON * tip - X_ON * tip).norm() * 1e6);
  ASSERT_TRUE(multi.ok) << multi.message;
  EXPECT_LT((multi.X_ON * tip - X_ON * tip).norm(), kTipError_m);
}

// The needle nearer the driver: the driver's conjugate image and the
// saturation lines its shank leaves are in the volume; they are in the
// unfiltered cloud and gone from the segmented one.
TEST(NeedlePerception, DriverImageAndSaturationLinesDoNotSurvive) {
  Bench b;
  const Pose X_ON = b.Place(b.Desired(7.0e-3, 5.0e-3, 0.6e-3, {0.1, -0.15, 0.2}));
  const Volume8 v = b.Scan();
  const SegmentationResult seg = SegmentNeedle(v, SegmentationOptions());
  ASSERT_TRUE(seg.ok) << seg.message;
  DebugPictures(b, v, seg, X_ON);
  const CloudStats st = Judge(b.s.needle, X_ON, seg.cloud_O);
  EXPECT_GT(seg.driver_pixels, 0) << "the driver's image is in this volume";
  EXPECT_GE(st.on_fraction, kOnSurfaceFraction);
  EXPECT_LT(st.worst_m, kNoArtefact_m);
  // the same volume with the driver clip, the artefact removal and the
  // outlier removal off: the artefacts are there
  SegmentationOptions raw;
  raw.driver_min_width_m = 1.0;
  raw.line_min_length_m = 1.0;
  raw.saturated_ascan_depth_m = 1.0;
  raw.outlier_neighbours = 1 << 30;
  const SegmentationResult unfiltered = SegmentNeedle(v, raw);
  ASSERT_TRUE(unfiltered.ok) << unfiltered.message;
  EXPECT_GT(Judge(b.s.needle, X_ON, unfiltered.cloud_O).worst_m, 4.0 * kNoArtefact_m);
}

TEST(NeedlePerception, AVolumeWithoutANeedleIsRefused) {
  Scenario s;
  s.oct.samples = Eigen::Vector3i(200, 400, 150);
  Volume8 v;
  v.depth = s.oct.samples.y(), v.ascans = s.oct.samples.x(), v.bscans = s.oct.samples.z();
  v.depth_pixel_m = s.oct.field_of_view_m.y() / v.depth;
  v.pattern = ScanPattern::Volume(s.oct);
  v.voxels.resize(static_cast<size_t>(v.depth) * v.ascans * v.bscans);
  std::mt19937 rng(3);
  std::uniform_int_distribution<int> noise(0, 90);  // the noise floor and a little speckle
  for (auto& x : v.voxels) x = static_cast<std::uint8_t>(noise(rng));
  const SegmentationResult seg = SegmentNeedle(v, SegmentationOptions());
  EXPECT_FALSE(seg.ok);
  EXPECT_NE(seg.message.find("no needle"), std::string::npos) << seg.message;
  EXPECT_TRUE(seg.cloud_O.empty());
}

TEST(NeedlePerception, IcpRefusesTooFewPointsAndAShapeThatIsNotTheNeedle) {
  const Scenario s;
  NeedleRegistration reg(s.needle, 40e-6);
  const Pose X_ON = Pose::Identity();
  std::vector<Eigen::Vector3d> few(20, Eigen::Vector3d(1e-3, 2e-3, 3e-3));
  IcpResult r = reg.Register(few, X_ON, IcpOptions());
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.message.find("fewer than"), std::string::npos) << r.message;
  // a flat 6 × 6 mm plate where the needle should be
  std::vector<Eigen::Vector3d> plate;
  for (double x = -6e-3; x <= 0.0; x += 100e-6)
    for (double z = -3e-3; z <= 3e-3; z += 100e-6) plate.emplace_back(x, 1.0e-3, z);
  IcpOptions quick;
  quick.max_iterations = 15;
  r = reg.Register(plate, X_ON, quick);
  EXPECT_FALSE(r.ok);
  EXPECT_FALSE(r.message.empty());
  std::vector<Eigen::Vector3d> bad = {Eigen::Vector3d(NAN, 0, 0)};
  bad.resize(500, Eigen::Vector3d::Zero());
  r = reg.Register(bad, X_ON, IcpOptions());
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.message.find("non-finite"), std::string::npos) << r.message;
}

}  // namespace
}  // namespace octsuture::sim
