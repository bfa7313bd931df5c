// libFuzzer target: the URDF reader (the UTF-8, depth and size bounds
// before the XML parser, then the robot model's own checks).
#include "fuzz_input.h"
#include "octsuture/kinematics/robot_model.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    (void)octsuture::RobotModel::FromUrdfString(std::string(reinterpret_cast<const char*>(data), size), "fuzz.urdf");
  } catch (const std::exception& e) {
    octsuture::fuzz::CheckRefusal(e);
  }
  return 0;
}
