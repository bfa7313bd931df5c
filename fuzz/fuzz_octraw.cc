// libFuzzer target: the raw-spectra reader (.octraw), header and B-scans,
// replayed through to the last sample.
#include "fuzz_input.h"
#include "octsuture/oct/oct.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = octsuture::fuzz::WriteInput(data, size, ".octraw");
  try {
    octsuture::RawReplayScanner replay(path);
    std::uint64_t sum = 0;
    replay.Acquire(replay.pattern(), [&](int, const std::uint16_t* spectra, int ascans, const std::uint8_t*) {
      const std::size_t n = static_cast<std::size_t>(ascans) * static_cast<std::size_t>(replay.sweep().k_samples);
      for (std::size_t i = 0; i < n; ++i) sum += spectra[i];
    });
    if (sum == 1) std::fputc(0, stderr);  // keeps the reads
  } catch (const std::exception& e) {
    octsuture::fuzz::CheckRefusal(e);
  }
  return 0;
}
