#include "hil/bench.h"

#include <stdexcept>

#ifdef OCTSUTURE_HAVE_ATS
#include "hil/alazar_digitizer.h"
#endif

namespace octsuture::hil {

EgmLinkOptions LinkOptionsFromScenario(const Scenario& s, const std::string& log_path) {
  const Scenario::Hil& h = s.hil;
  EgmLinkOptions o;
  o.local = ParseUdpEndpoint(h.egm.host, h.egm.port, "hil.egm.host / hil.egm.port");
  o.connect_timeout_s = h.egm.connect_timeout_s;
  o.start_tolerance_rad = h.egm.start_tolerance_rad;
  o.rest_speed_rad_s = h.egm.rest_speed_rad_s;
  o.settle_s = h.egm.settle_s;
  o.settle_timeout_s = h.egm.settle_timeout_s;
  o.realtime_priority = h.egm.realtime_priority;
  o.log_path = log_path;
  static_cast<SafetySettings&>(o.safety) = h.safety;
  return o;
}

TipFunction NominalTip(const Workcell& w) {
  const Pose X_EN = w.X_EN_nominal;
  const Eigen::Vector3d p_N = w.needle.p_NTip();
  const RobotModel* robot = &w.robot;
  const int tool = w.tool_link;
  return [robot, tool, X_EN, p_N](const JointVector& q) { return Eigen::Vector3d(robot->FramePose(q, tool) * X_EN * p_N); };
}

std::unique_ptr<FakeScanWaveform> MakeGalvo(const Scenario& s) {
  const double m = s.hil.galvo_margin_m;
  const Eigen::Vector3d& f = s.oct.field_of_view_m;
  return std::make_unique<FakeScanWaveform>(-m, f.x() + m, -m, f.z() + m);
}

BenchOct MakeBenchOct(const Scenario& s) {
  BenchOct b;
  const Scenario::Hil& h = s.hil;
  b.galvo = MakeGalvo(s);
  const SweepModel sweep = SweepModel::FromScenario(s.oct);
  if (h.digitizer.board == "replay") {
    b.source = std::make_unique<RawReplayScanner>(ProjectPath(h.digitizer.replay));
    b.board = std::make_unique<SourceBoard>(b.source.get(), b.galvo.get());
  } else if (h.digitizer.board == "alazar") {
#ifdef OCTSUTURE_HAVE_ATS
    AlazarOptions a;
    a.system_id = static_cast<uint32_t>(h.digitizer.system_id);
    a.board_id = static_cast<uint32_t>(h.digitizer.board_id);
    a.trigger_level = static_cast<uint32_t>(h.digitizer.trigger_level);
    b.board = std::make_unique<AlazarDigitizer>(a);
#else
    throw std::runtime_error(
        "key 'hil.digitizer.board': 'alazar' needs AlazarTech's ATS-SDK (AlazarApi.h, libATSApi), which this build "
        "did not find; install it and build again, or use 'replay'");
#endif
  } else {
    throw std::runtime_error("key 'hil.digitizer.board': '" + h.digitizer.board +
                             "' is the simulated world's board (hil.world: simulated)");
  }
  DigitizerScannerOptions d;
  d.buffer_timeout_s = h.digitizer.buffer_timeout_s;
  d.posted_buffers = h.digitizer.posted_buffers;
  b.scanner = std::make_unique<DigitizerScanner>(b.board.get(), b.galvo.get(),
                                                 b.source ? b.source->sweep() : sweep, d);
  return b;
}

}  // namespace octsuture::hil
