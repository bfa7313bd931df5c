#include "trial.h"

#include <chrono>

#include "oct_sim.h"
#include "octsuture/ik.h"
#include "scene.h"
#include "sim_arm.h"
#include "tissue.h"

namespace octsuture::sim {
namespace {

double Since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// the arm out of the beam's way for a scan (home holds the needle over the
// volume's centre): turned away about joint 1, clear of the stage and the
// scanner head
JointVector ParkPose(const Scenario& s) {
  JointVector q = s.robot.q_home_rad;
  q[0] -= 0.5;
  return q;
}

}  // namespace

TrialRecord RunTrial(const Scenario& scenario, const std::string& source, const TrialOptions& opt) {
  const auto wall0 = std::chrono::steady_clock::now();
  TrialRecord rec;
  rec.s = scenario;
  const Scenario& s = rec.s;
  auto stage = [&](const char* name) {
    rec.stage = name;
    if (opt.on_stage) opt.on_stage(name);
  };
  auto fail = [&](const std::string& why) {
    rec.message = why;
    rec.wall_s = Since(wall0);
    return rec;
  };
  // the world
  const Workcell w = Workcell::FromScenario(s, source);
  rec.truth = SampleTruth(s, w);
  Tissue tissue(s, w.X_LW.inverse() * TissueFrameInBench(s));
  SceneOptions so;
  so.has_true_X_WO = true;
  so.true_X_WO = rec.truth.X_WO;
  Scene scene(s, w, rec.truth.X_EN, tissue, so);
  scene.SetJointPositions(s.robot.q_home_rad);
  SimArmOptions ao;
  ao.repeatability_m = s.errors.repeatability ? s.robot.repeatability_m : 0.0;
  ao.seed = s.seed ^ 0xa53ULL;
  SimArm arm(&scene, w.robot, nullptr, ao);
  SimOctScanner scanner(s, scene, tissue, rec.truth.X_WO);

  // 1. calibration on the bare stage (the tissue goes on after it)
  stage("calibrate");
  auto t0 = std::chrono::steady_clock::now();
  scanner.set_image_tissue(false);
  rec.calibration = RunCalibration(arm, scanner, w, s, CalibrationProcedureOptions::FromScenario(s));
  rec.calibrate_s = Since(t0);
  if (!rec.calibration.ok) return fail("calibration: " + rec.calibration.message);
  const Pose X_EN = rec.calibration.final_result.X_EN, X_WO = rec.calibration.final_result.X_WO;
  rec.X_EN_error_m = TranslationError(X_EN, rec.truth.X_EN);
  rec.X_EN_error_rad = RotationError(X_EN, rec.truth.X_EN);
  rec.X_WO_error_m = TranslationError(X_WO, rec.truth.X_WO);
  rec.X_WO_error_rad = RotationError(X_WO, rec.truth.X_WO);

  // the tissue is in place now: the world's own collision model has it
  const CollisionChecker world_checker = w.MakeChecker(rec.truth.X_EN);
  CollisionOptions in_tissue = w.collision;
  in_tissue.allow_needle_in_tissue = true;
  const CollisionChecker world_stitch_checker = w.MakeChecker(rec.truth.X_EN, in_tissue);
  const CollisionChecker approach_checker = w.MakeChecker(X_EN), stitch_checker = w.MakeChecker(X_EN, in_tissue);
  const JointVector q_park = ParkPose(s);
  try {
    const JointVector q = arm.JointPositions();
    arm.Execute({{0.0, 3.0, 5.0}, {q, s.robot.q_home_rad, q_park}});
  } catch (const std::exception& e) {
    return fail(std::string("moving the arm clear of the scanner: ") + e.what());
  }
  arm.SetChecker(&world_checker);

  // 2. the wound: one B-scan across the middle of the field
  stage("analyse");
  t0 = std::chrono::steady_clock::now();
  scanner.set_image_tissue(true);
  const auto& fov = s.oct.field_of_view_m;
  const ScanPattern bscan = ScanPattern::Bscan(0.5 * fov.x(), 0.5 * fov.z(), 0.0, fov.x(), s.oct.samples.x());
  const ProcessorConfig pc = ProcessorConfig::FromScenario(s.oct);
  rec.wound_bscan = ScanVolume(scanner, bscan, pc, X_WO);
  rec.wound = AnalyzeWound(rec.wound_bscan, 0, opt.wound);
  rec.analyse_s = Since(t0);
  rec.true_wound = TrueWoundAlongBscan(tissue, rec.truth.X_WO, bscan);
  if (rec.wound.ok && rec.true_wound.ok) {
    rec.keypoint_error_m = {(rec.wound.start.p_O - rec.true_wound.start_O).norm(),
                            (rec.wound.end.p_O - rec.true_wound.end_O).norm(),
                            rec.true_wound.DeepestDistance(rec.wound.deepest.p_O, 10e-6)};
  }
  if (!rec.wound.ok) return fail("wound analysis: " + rec.wound.message);

  // 3. the plan and its joint path
  stage("plan");
  t0 = std::chrono::steady_clock::now();
  // the paper's 80 % first; when the driver would reach the tissue before
  // the tip is out (or the arc is too long), shallower in 5 % steps to 50 %
  SuturePlanOptions po;
  po.grasp_arc_position_m = s.grasp.nominal.arc_position_m;
  try {
    arm.Execute({{0.0, 2.0}, {arm.JointPositions(), s.robot.q_home_rad}});  // paths start from home
  } catch (const std::exception& e) {
    return fail(std::string("moving the arm home: ") + e.what());
  }
  for (double f = po.depth_fraction; f >= po.min_depth_fraction - 1e-12; f -= po.depth_step) {
    SuturePlanOptions pf = po;
    pf.depth_fraction = f;
    pf.min_depth_fraction = f;
    stage("plan");
    rec.plan = PlanSuture(rec.wound, s.needle, pf);
    if (!rec.plan.ok && rec.plan.too_long) continue;
    if (!rec.plan.ok) break;
    stage("path");
    rec.path = PlanSuturePath(rec.plan, rec.wound, w, X_WO, X_EN, arm.JointPositions(), approach_checker,
                              stitch_checker, s.ik, opt.path);
    if (rec.path.ok || !rec.path.collides_before_exit) break;
  }
  rec.plan_s = Since(t0);
  if (!rec.plan.ok) return fail("plan: " + rec.plan.message);
  if (!rec.path.ok) return fail("joint path: " + rec.path.message);

  // 4. open loop, then withdrawal, pull-through and relaxation
  stage("execute");
  t0 = std::chrono::steady_clock::now();
  InsertionOptions io;
  io.angular_speed_rad_s = opt.path.angular_speed_rad_s;
  rec.insertion = ExecuteStitch(s, rec.truth, tissue, scene, arm, rec.path.approach, rec.path.stitch,
                                world_stitch_checker, io);
  rec.execute_s = Since(t0);
  if (!rec.insertion.ok) return fail("execution: " + rec.insertion.message);
  for (int i = 0; i < 4; ++i) rec.truth_error_O[i] = rec.insertion.p_O_relaxed[i] - rec.plan.points_O[i];
  // the driver back out of the beam (the needle is out of the tissue now):
  // back along the stitch's milestones, which the world let it pass, then
  // home and the park pose
  try {
    arm.SetChecker(&world_stitch_checker);
    JointTrajectory back;
    const JointTrajectory& st = rec.path.stitch;
    const double T = st.t_s.back();
    back.t_s.push_back(0.0);
    back.q_rad.push_back(arm.JointPositions());
    for (size_t k = st.q_rad.size() - 1; k-- > 0;) {
      back.t_s.push_back(T - st.t_s[k]);
      back.q_rad.push_back(st.q_rad[k]);
    }
    back.t_s.push_back(back.t_s.back() + rec.path.approach.t_s.back());
    back.q_rad.push_back(s.robot.q_home_rad);
    back.t_s.push_back(back.t_s.back() + 3.0);
    back.q_rad.push_back(q_park);
    arm.Execute(back);
    arm.SetChecker(&world_checker);
  } catch (const std::exception& e) {
    return fail(std::string("moving the arm clear after the stitch: ") + e.what());
  }

  // 5. grading from OCT
  stage("grade");
  t0 = std::chrono::steady_clock::now();
  TrialOptions o = opt;
  o.grading.group_index = TissueGroupIndex(s);
  rec.grading_volume = ScanVolume(scanner, GradingPattern(rec.plan, rec.wound, s.oct, o.grading), pc, X_WO);
  rec.grade = GradeSuture(rec.grading_volume, rec.plan, o.grading);
  rec.grade_s = Since(t0);
  if (!rec.grade.ok) return fail("grading: " + rec.grade.message);
  for (int i = 0; i < 4; ++i) rec.grader_error_O[i] = rec.grade.points_O[i] - rec.insertion.p_O_relaxed[i];
  stage("done");
  rec.ok = true;
  rec.wall_s = Since(wall0);
  return rec;
}

ScriptedGrade GradeScriptedStitch(const Scenario& s, const Eigen::Vector3d& plan_offset_O, SutureGradingOptions o) {
  ScriptedGrade out;
  const Workcell w = Workcell::FromScenario(s, "(scripted stitch)");
  const TrialTruth truth = SampleTruth(s, w);
  Tissue tissue(s, w.X_LW.inverse() * TissueFrameInBench(s));
  SceneOptions so;
  so.has_true_X_WO = true;
  so.true_X_WO = truth.X_WO;
  Scene scene(s, w, truth.X_EN, tissue, so);
  const Pose X_OT = truth.X_WO.inverse() * tissue.X_WT();
  const ProcessorConfig processing = ProcessorConfig::FromScenario(s.oct);
  // the wound's B-scan before the stitch (the arm turned away): the plane
  const JointVector away = ParkPose(s);
  scene.SetJointPositions(away);
  WoundAnalysis before;
  {
    SimOctScanner scanner(s, scene, tissue, truth.X_WO);
    const Eigen::Vector3d c = X_OT * Eigen::Vector3d(tissue.wound().CentreX(0.0), 0.0, 0.0);
    const Volume8 v = ScanVolume(
        scanner, ScanPattern::Bscan(c.x(), c.z(), 0.0, s.oct.field_of_view_m.x(), s.oct.samples.x()), processing, truth.X_WO);
    before = AnalyzeWound(v, 0);
  }
  if (!before.ok) {
    out.message = "wound analysis: " + before.message;
    return out;
  }
  scene.SetJointPositions(s.robot.q_home_rad);
  out.stitch = RunInsertion(s, w, truth, tissue, scene);
  if (!out.stitch.ok) {
    out.message = "stitch: " + out.stitch.message;
    return out;
  }
  scene.SetJointPositions(away);
  SuturePlan plan;
  plan.ok = true;
  plan.points_O = out.stitch.p_O_relaxed;
  for (auto& p : plan.points_O) p += plan_offset_O;
  plan.centre_O = X_OT * out.stitch.p_TC + plan_offset_O;
  plan.radius_m = std::hypot(s.needle.radius_m(), s.needle.tip_length_m);
  o.group_index = TissueGroupIndex(s);
  SimOctScanner scanner(s, scene, tissue, truth.X_WO);
  const Volume8 v = ScanVolume(scanner, GradingPattern(plan, before, s.oct, o), processing, truth.X_WO);
  out.grade = GradeSuture(v, plan, o);
  if (!out.grade.ok) {
    out.message = "grading: " + out.grade.message;
    return out;
  }
  for (int i = 0; i < 4; ++i) out.error_m[i] = (out.grade.points_O[i] - out.stitch.p_O_relaxed[i]).norm();
  out.ok = true;
  return out;
}

}  // namespace octsuture::sim
