// What the fuzz targets share: the input written to a file of the process's
// own (the readers under test take a path, as the tool does), and the rule
// that a reader may refuse an input only with an exception that says why.
#pragma once

#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <stdexcept>
#include <string>

namespace octsuture::fuzz {

inline std::string WriteInput(const std::uint8_t* data, std::size_t size, const char* suffix) {
  const std::string path = "/tmp/octsuture_fuzz_" + std::to_string(::getpid()) + suffix;
  FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) throw std::logic_error("cannot write the fuzz input " + path);
  if (size > 0 && std::fwrite(data, 1, size, f) != size) throw std::logic_error("cannot write the fuzz input " + path);
  std::fclose(f);
  return path;
}

// a refusal must name what it refuses: an empty message is a defect
inline void CheckRefusal(const std::exception& e) {
  if (std::string(e.what()).empty()) __builtin_trap();
}

}  // namespace octsuture::fuzz
