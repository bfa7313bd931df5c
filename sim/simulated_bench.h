// The bench's software on the simulated world (backend: hil, hil.world:
// simulated): the core's Arm is the EGM link (hil/egm_arm.h) over UDP on
// the loopback, answered by the fake controller (hil/fake_egm.h) on its own
// thread, whose plant is the world's arm (streamed cycle by cycle through
// its servo, the needle–tissue coupling included); the core's OctScanner is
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
#include "octsuture/procedure/procedure.h"
#include "sim/world.h"

namespace octsuture::sim {

class SimulatedBench {
 public:
  // log_path: the link's cycle log (empty: none)
  SimulatedBench(World& world, const Scenario& s, const std::string& log_path);
  ~SimulatedBench();
  SimulatedBench(const SimulatedBench&) = delete;
  SimulatedBench& operator=(const SimulatedBench&) = delete;

  Arm& arm();
  OctScanner& scanner() { return *scanner_; }
  // the world's hooks, each under the world's lock
  ProcedureHooks Hooks(const ProcedureHooks& base);

 private:
  class Plant;
  class StreamingArm;
  class LockedScanner;
  std::mutex mutex_;  // the world
  std::unique_ptr<hil::EgmArm> link_;
  std::unique_ptr<Plant> plant_;
  std::unique_ptr<hil::FakeEgmController> controller_;
  std::unique_ptr<StreamingArm> arm_;
  std::unique_ptr<LockedScanner> source_;
  std::unique_ptr<hil::FakeScanWaveform> galvo_;
  std::unique_ptr<hil::SourceBoard> board_;
  std::unique_ptr<hil::DigitizerScanner> scanner_;
  std::atomic<bool> quit_{false};
  std::thread thread_;
};

}  // namespace octsuture::sim
