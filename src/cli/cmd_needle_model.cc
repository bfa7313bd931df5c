// octsuture needle-model: the needle's geometry and its model cloud (the "CAD
// model" ICP registers against), as PLY.
#include <CLI/CLI.hpp>

#include <iomanip>
#include <sstream>
#include <iostream>

#include "common.h"
#include "octsuture/kinematics/needle.h"

namespace octsuture::cli {
namespace {

void Run(const CommonArgs& a) {
  const Scenario s = LoadFromArgs(a);
  const NeedleGeometry& g = s.needle;
  const auto cloud = SampleNeedleSurface(g, s.needle_cloud_spacing_m);
  size_t tip = 0;
  for (const auto& p : cloud) tip += p.tip;
  const std::string dir = PrepareOutDir(a, "needle-model", s);
  WriteNeedlePly(cloud, dir + "/needle_model.ply");
  auto mm = [](const Eigen::Vector3d& p) {
    std::ostringstream o;
    o << std::fixed << std::setprecision(4) << "(" << p.x() * 1e3 << ", " << p.y() * 1e3 << ", " << p.z() * 1e3 << ") mm";
    return o.str();
  };
  std::cout << std::fixed << std::setprecision(4) << "needle: radius " << g.radius_m() * 1e3 << " mm, width "
            << g.width_m * 1e3 << " mm, body " << g.body_length_m() * 1e3 << " mm + tip " << g.tip_length_m * 1e3
            << " mm\n  reference points in N: tip " << mm(g.p_NTip()) << ", body " << mm(g.p_NBody()) << ", tail "
            << mm(g.p_NTail()) << "; circle centre " << mm(g.p_NC()) << "\n  model cloud: " << cloud.size()
            << " points (" << tip << " on the tip), spacing " << s.needle_cloud_spacing_m * 1e6 << " um\nwrote " << dir
            << "/needle_model.ply (frame N, mm; property 'tip' = 1 on the tip)\n";
}

const Register reg{{"needle-model", "Write the needle's model cloud (PLY, tip points labelled) and its reference points",
                    [](CLI::App* sub) {
                      auto a = std::make_shared<CommonArgs>();
                      AddCommonOptions(sub, a.get());
                      sub->callback([a] { Run(*a); });
                    }}};

}  // namespace
}  // namespace octsuture::cli
