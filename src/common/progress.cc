#include "octsuture/progress.h"

#include <algorithm>
#include <cstdio>
#include <iostream>
#include <sstream>

#include <unistd.h>

namespace octsuture {

Progress::Progress(std::string label, std::size_t total, std::ostream* out)
    : label_(std::move(label)), total_(total == 0 ? 1 : total), out_(out ? out : &std::cerr),
      tty_(out == nullptr && isatty(fileno(stderr))), start_(std::chrono::steady_clock::now()), last_draw_(start_) {}

Progress::~Progress() { Finish(); }

std::string Progress::FormatSeconds(double s) {
  char buf[32];
  if (s < 60.0) std::snprintf(buf, sizeof buf, "%.1f s", s);
  else if (s < 3600.0) std::snprintf(buf, sizeof buf, "%d m %02d s", static_cast<int>(s) / 60, static_cast<int>(s) % 60);
  else std::snprintf(buf, sizeof buf, "%d h %02d m", static_cast<int>(s) / 3600, (static_cast<int>(s) % 3600) / 60);
  return buf;
}

void Progress::Update(std::size_t done) {
  done_ = std::min(done, total_);  // never past the end (a bar of negative length)
  const auto now = std::chrono::steady_clock::now();
  if (tty_) {
    if (now - last_draw_ > std::chrono::milliseconds(100)) {
      last_draw_ = now;
      Draw(false);
    }
  } else {
    const int decile = static_cast<int>(10 * done_ / total_);
    if (decile != last_decile_ && decile < 10) {
      last_decile_ = decile;
      Draw(false);
    }
  }
}

void Progress::Finish() {
  if (finished_) return;
  finished_ = true;
  Draw(true);
}

void Progress::Draw(bool final_line) {
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  const double frac = static_cast<double>(done_) / static_cast<double>(total_);
  constexpr int kWidth = 24;
  const int filled = static_cast<int>(frac * kWidth);
  std::ostringstream line;
  line << label_ << " [" << std::string(filled, '#') << std::string(kWidth - filled, '.') << "] "
       << static_cast<int>(100.0 * frac) << "% " << done_ << "/" << total_ << "  " << FormatSeconds(elapsed);
  if (!final_line && done_ > 0) line << ", ETA " << FormatSeconds(elapsed * (1.0 - frac) / frac);
  if (tty_) *out_ << "\r" << line.str() << "\x1b[K" << (final_line ? "\n" : "") << std::flush;
  else *out_ << line.str() << "\n" << std::flush;
}

}  // namespace octsuture
