// libFuzzer target: the scenario reader (YAML: keys, types, ranges, the
// robot's URDF the scenario names).
#include "fuzz_input.h"
#include "octsuture/scenario.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = octsuture::fuzz::WriteInput(data, size, ".yaml");
  try {
    (void)octsuture::LoadScenario(path);
  } catch (const std::exception& e) {
    octsuture::fuzz::CheckRefusal(e);
  }
  return 0;
}
