// libFuzzer target: the NRRD volume reader.
#include "fuzz_input.h"
#include "octsuture/oct/oct.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = octsuture::fuzz::WriteInput(data, size, ".nrrd");
  try {
    const octsuture::Volume8 v = octsuture::ReadNrrd(path);
    std::uint64_t sum = 0;
    for (std::uint8_t x : v.voxels) sum += x;
    if (sum == 1) std::fputc(0, stderr);
  } catch (const std::exception& e) {
    octsuture::fuzz::CheckRefusal(e);
  }
  return 0;
}
