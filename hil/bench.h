// The bench made from a scenario (backend: hil): the EGM link's and the
// supervisor's settings (hil.egm.*, hil.safety.*), the needle tip's
// workspace from the workcell the pipeline believes, and the OCT's
// digitizer and galvanometers (hil.digitizer.*, hil.galvo.*).
#pragma once

#include <memory>
#include <string>

#include "hil/digitizer.h"
#include "hil/egm_arm.h"
#include "octsuture/kinematics/workcell.h"
#include "octsuture/scenario.h"

namespace octsuture::hil {

// the link's options; log_path: its cycle log (empty: none)
EgmLinkOptions LinkOptionsFromScenario(const Scenario& s, const std::string& log_path);
// the needle tip in W for joints q, through the URDF and the nominal grasp
TipFunction NominalTip(const Workcell& w);
// the galvanometers' stand-in, its field the volume's and hil.galvo.margin_m beyond
std::unique_ptr<FakeScanWaveform> MakeGalvo(const Scenario& s);

// The bench's OCT (hil.world none): its galvanometers (the fake waveform —
// a galvanometer driver is not built in), its board (alazar where the
// ATS-SDK is built in, or replay) and the scanner over them.  Throws naming
// the key when the board asked for is not in this build.
struct BenchOct {
  std::unique_ptr<FakeScanWaveform> galvo;
  std::unique_ptr<OctScanner> source;  // replay: the recording
  std::unique_ptr<Digitizer> board;
  std::unique_ptr<DigitizerScanner> scanner;
};
BenchOct MakeBenchOct(const Scenario& s);

}  // namespace octsuture::hil
