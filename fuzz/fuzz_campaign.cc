// libFuzzer target: the campaign reader (YAML: keys, types, ranges, the
// axes crossed into cells and every cell's scenario loaded). The base
// scenario is the repository's default whatever `base` says (a fuzz input
// lives in /tmp, where a relative base would name nothing); `base` is still
// read and checked as a key.
#include "fuzz_input.h"
#include "octsuture/campaign.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = octsuture::fuzz::WriteInput(data, size, ".campaign.yaml");
  try {
    (void)octsuture::LoadCampaign(path, octsuture::ProjectPath("scenarios/default.yaml"));
  } catch (const std::exception& e) {
    octsuture::fuzz::CheckRefusal(e);
  }
  return 0;
}
