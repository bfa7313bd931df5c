// octsuture render: pictures of the simulated world from its named cameras.
#include <CLI/CLI.hpp>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>

#include "common.h"
#include "octsuture/kinematics/ik.h"
#include "octsuture/kinematics/workcell.h"
#include "sim/insertion.h"
#include "sim/render.h"
#include "sim/world.h"

namespace octsuture::cli {
namespace {

struct Args {
  CommonArgs common;
  std::vector<std::string> cameras;
  int width = 1280, height = 960;
  std::string pose = "home";
  bool insertion = false;
  double frame_period_s = 0.2;
};

// a scripted stitch, a frame from the close-up camera every frame_period_s
void RunInsertionFrames(const Args& a, sim::World& world, sim::OffscreenRenderer& renderer, const std::string& dir) {
  std::filesystem::create_directories(dir + "/insertion");
  int frame = 0;
  world.SetFrameCallback(a.frame_period_s, [&](sim::Scene& scene, double t, const char* phase) {
    renderer.UploadMesh(scene.model(), scene.tissue_mesh());
    char name[64];
    std::snprintf(name, sizeof name, "/insertion/frame_%04d.png", frame++);
    sim::WritePng(renderer.Render(scene.model(), scene.data(), "closeup"), dir + name);
    std::fprintf(stderr, "\rinsertion: t = %5.2f s (%s), %d frames", t, phase, frame);
  });
  world.scene().SetJointPositions(world.scenario().robot.q_home_rad);
  const sim::InsertionResult r = sim::RunInsertion(world);
  std::fprintf(stderr, "\n");
  std::cout << "insertion: " << (r.ok ? "done" : "FAILED: " + r.message) << ", " << r.account.crossings.size()
            << " surface crossings, largest track displacement " << r.account.max_track_displacement_m * 1e3 << " mm, "
            << frame << " frames in " << dir << "/insertion/\n";
  if (std::system("command -v ffmpeg > /dev/null 2>&1") == 0) {
    const std::string cmd = "ffmpeg -loglevel error -y -framerate 10 -i '" + dir + "/insertion/frame_%04d.png' -pix_fmt yuv420p '" +
                            dir + "/insertion.mp4'";
    if (std::system(cmd.c_str()) == 0) std::cout << "wrote " << dir << "/insertion.mp4\n";
  }
}

void Run(const Args& a) {
  const Scenario s = LoadFromArgs(a.common);
  sim::WorldOptions wo;
  wo.offscreen_width = a.width;
  wo.offscreen_height = a.height;
  sim::World world(s, a.common.scenario_path, wo);
  const Workcell& w = world.workcell();
  sim::Scene& scene = world.scene();
  JointVector q = s.robot.q_home_rad;
  if (a.pose == "over-wound") {
    // the needle's tip just above the wound's near rim, nominal orientation (IK on the true grasp)
    Pose X_ON = w.NominalX_ON(s);
    X_ON.translation().y() = 1.0e-3;
    SolveIk(w.robot, w.tool_link, world.truth().X_EN, w.X_WO * X_ON, s.robot.q_home_rad, &q, s.ik);
  }
  scene.SetJointPositions(q);
  const std::string dir = PrepareOutDir(a.common, "render", s);
  sim::OffscreenRenderer renderer(scene.model(), a.width, a.height);
  const std::vector<std::string> cams = a.cameras.empty() ? scene.CameraNames() : a.cameras;
  for (const auto& c : cams) {
    const std::string path = dir + "/" + c + ".png";
    sim::WritePng(renderer.Render(scene.model(), scene.data(), c), path);
    std::cout << "wrote " << path << "\n";
  }
  if (a.insertion) RunInsertionFrames(a, world, renderer, dir);
}

const Register reg{{"render", "Pictures of the simulated world (PNG) from its cameras, headless",
                    [](CLI::App* sub) {
                      auto a = std::make_shared<Args>();
                      AddCommonOptions(sub, &a->common);
                      sub->add_option("--camera", a->cameras, "camera name (repeatable; default: all of overview, closeup, wound)");
                      sub->add_option("--width", a->width, "picture width (px)")->capture_default_str()->check(CLI::Range(16, 4096));
                      sub->add_option("--height", a->height, "picture height (px)")->capture_default_str()->check(CLI::Range(16, 4096));
                      sub->add_option("--pose", a->pose, "robot pose: home, or over-wound (needle just above the wound)")
                          ->capture_default_str()->check(CLI::IsMember({"home", "over-wound"}));
                      sub->add_flag("--insertion", a->insertion, "also run a scripted stitch and write its frames (and an MP4 with ffmpeg)");
                      sub->add_option("--frame-period", a->frame_period_s, "simulated seconds between frames of --insertion")
                          ->capture_default_str()->check(CLI::PositiveNumber);
                      sub->callback([a] { Run(*a); });
                    }}};

}  // namespace
}  // namespace octsuture::cli
