// octsuture check-scenario: load, validate and sanity-check a scenario.
#include <CLI/CLI.hpp>

#include <iomanip>
#include <iostream>

#include "common.h"
#include "octsuture/kinematics/ik.h"
#include "octsuture/kinematics/workcell.h"

namespace octsuture::cli {
namespace {

struct Args {
  CommonArgs common;
  bool print = false;
  bool list_keys = false;
};

int Run(const Args& a) {
  if (a.list_keys) {
    for (const auto& [k, d] : ScenarioKeys()) std::cout << std::left << std::setw(36) << k << d << "\n";
    return 0;
  }
  const Scenario s = LoadFromArgs(a.common);
  const Workcell w = Workcell::FromScenario(s, a.common.scenario_path);
  std::cout << a.common.scenario_path << ": valid scenario '" << s.name << "', seed " << s.seed << ", backend "
            << s.backend << "\n";
  std::cout << "  robot: " << w.robot.source() << " (" << w.robot.num_links() << " links, " << w.robot.num_joints()
            << " joints)\n";
  std::cout << std::fixed << std::setprecision(4);
  std::cout << "  needle: radius " << w.needle.radius_m() * 1e3 << " mm, width " << w.needle.width_m * 1e3
            << " mm, body angle " << w.needle.body_angle_rad() * 180.0 / 3.141592653589793 << " deg\n";

  // the home configuration: free of collisions, and the needle where the scenario says
  const CollisionChecker checker = w.MakeChecker(w.X_EN_nominal);
  const CollisionReport home = checker.Check(s.robot.q_home_rad);
  std::cout << "  home configuration: " << (home.collision ? "IN COLLISION" : "collision-free")
            << ", closest pair " << home.closest.body_a << " / " << home.closest.body_b << " at "
            << home.closest.clearance_m * 1e3 << " mm\n";
  const Pose X_WN_home = w.robot.FramePose(s.robot.q_home_rad, w.tool_link) * w.X_EN_nominal;
  const Pose X_WN_nominal = w.X_WO * w.NominalX_ON(s);
  std::cout << "  needle at home vs nominal pose at the volume centre: "
            << TranslationError(X_WN_home, X_WN_nominal) * 1e3 << " mm, "
            << RotationError(X_WN_home, X_WN_nominal) << " rad\n";
  JointVector q;
  const IkSummary ik = SolveIk(w.robot, w.tool_link, w.X_EN_nominal, X_WN_nominal, s.robot.q_home_rad, &q, s.ik);
  std::cout << "  IK to the nominal pose: " << ik.message << " (" << ik.iterations << " iterations)\n";
  if (a.print) std::cout << "\n" << ScenarioToYaml(s, "resolved scenario");
  if (!a.common.out_dir.empty()) {
    const std::string dir = PrepareOutDir(a.common, "check-scenario", s);
    std::cout << "  resolved scenario written to " << dir << "/scenario.resolved.yaml\n";
  }
  if (home.collision) {
    std::cerr << "octsuture: error: " << a.common.scenario_path << ": key 'robot.q_home_rad': the home configuration collides ("
              << home.closest.body_a << " / " << home.closest.body_b << ")\n";
    return 1;
  }
  if (!ik.converged) {
    std::cerr << "octsuture: error: " << a.common.scenario_path
              << ": the nominal needle pose at the OCT volume's centre is unreachable: " << ik.message << "\n";
    return 1;
  }
  return 0;
}

const Register reg{{"check-scenario", "Validate a scenario (keys, types, ranges, URDF, home configuration) and summarise it",
                    [](CLI::App* sub) {
                      auto args = std::make_shared<Args>();
                      args->common.scenario_path = "";
                      args->common.bench = true;
                      sub->add_option("scenario", args->common.scenario_path, "scenario YAML file");
                      sub->add_option("--out", args->common.out_dir, "also write the resolved scenario into this folder");
                      AddSeedOption(sub, &args->common.seed);
                      AddForceOption(sub, &args->common.force);
                      sub->add_option("--set", args->common.sets, "override a scenario key (repeatable)");
                      sub->add_flag("--print", args->print, "print the fully resolved scenario");
                      sub->add_flag("--list-keys", args->list_keys, "list every scenario key with its meaning");
                      sub->callback([args, sub] {
                        if (args->common.scenario_path.empty() && !args->list_keys)
                          throw CLI::RequiredError("scenario");
                        const int rc = Run(*args);
                        if (rc != 0) throw CLI::RuntimeError(rc);
                      });
                    }}};

}  // namespace
}  // namespace octsuture::cli
