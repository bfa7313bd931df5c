// The bench's software on the simulated world (backend: hil, hil.world:
// simulated): the core's Arm is the EGM link (hil/egm_arm.h) over UDP on
// the loopback, answered by the fake controller (hil/fake_egm.h), whose
// plant is the world's arm (streamed cycle by cycle through its servo, the
// needle–tissue coupling included).  The fake runs where hil.egm.fake says:
// on a thread here (thread), or as `octsuture fake-egm --world-port` in a
// process of its own, started here (process) or by the operator (external),
// moving the world's arm over the plant's wire (hil/plant_wire.h) that this
// serves on the loopback.  The core's OctScanner is
// the digitizer path (hil/digitizer.h) on a board fed by the world's
// scanner, in the board's sample format.  One lock keeps the world's
// physics, its scans and its hooks apart.
//
// The simulated world is not real-time: the controller's clock is the
// world's (its cycles run as fast as the world steps while the arm moves),
// so the link's watchdog (hil.safety.watchdog_s) must allow the world's
// longest step.
#pragma once

#include <atomic>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "hil/digitizer.h"
#include "hil/egm_arm.h"
#include "hil/fake_egm.h"
#include "hil/plant_wire.h"
#include "octsuture/procedure/procedure.h"
#include "sim/world.h"

namespace octsuture::sim {

struct SimulatedBenchOptions {
  std::string log_path;  // the link's cycle log (empty: none)
  // hil.egm.fake process: the octsuture executable that runs fake-egm
  // (empty: the one SetFakeEgmProgram named)
  std::string fake_program;
  // and where the fake's output goes (empty: beside the log, or nowhere)
  std::string fake_output;
};

// The octsuture executable for hil.egm.fake process where the bench's
// options name none (the command-line program names itself at its start)
void SetFakeEgmProgram(const std::string& path);

class SimulatedBench {
 public:
  SimulatedBench(World& world, const Scenario& s, const SimulatedBenchOptions& o);
  ~SimulatedBench();
  SimulatedBench(const SimulatedBench&) = delete;
  SimulatedBench& operator=(const SimulatedBench&) = delete;

  Arm& arm();
  OctScanner& scanner() { return *scanner_; }
  // the fake controller out of this process (hil.egm.fake process or
  // external), where it has stopped or the wire has ended: what is known of
  // why ("" while all is well, and for thread)
  std::string FakeTrouble();
  // the world's hooks, each under the world's lock
  ProcedureHooks Hooks(const ProcedureHooks& base);

 private:
  class Plant;
  class StreamingArm;
  class LockedScanner;
  std::mutex mutex_;  // the world
  std::unique_ptr<hil::EgmArm> link_;
  std::unique_ptr<Plant> plant_;
  std::unique_ptr<hil::FakeEgmController> controller_;  // thread
  std::unique_ptr<hil::PlantServer> wire_;              // process, external
  int child_ = -1;                                      // process: the fake's pid
  std::string child_output_;
  std::mutex trouble_mutex_;
  std::string wire_ended_;
  std::unique_ptr<StreamingArm> arm_;
  std::unique_ptr<LockedScanner> source_;
  std::unique_ptr<hil::FakeScanWaveform> galvo_;
  std::unique_ptr<hil::SourceBoard> board_;
  std::unique_ptr<hil::DigitizerScanner> scanner_;
  std::atomic<bool> quit_{false};
  std::thread thread_;
};

}  // namespace octsuture::sim
