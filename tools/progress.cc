#include "tools/progress.h"

#include <cstdio>
#include <unistd.h>

namespace wheelsight::tools {

ProgressBar::ProgressBar(std::string label, bool quiet)
    : label_(std::move(label)), enabled_(!quiet && isatty(fileno(stderr))),
      start_(std::chrono::steady_clock::now()), last_(start_) {}

ProgressBar::~ProgressBar() {
  if (drawn_) std::fprintf(stderr, "\n");
}

void ProgressBar::Update(int done, int total) {
  if (!enabled_ || total <= 0) return;
  const auto now = std::chrono::steady_clock::now();
  if (done < total && now - last_ < std::chrono::milliseconds(100)) return;
  last_ = now;
  const double elapsed = std::chrono::duration<double>(now - start_).count();
  const int width = 30;
  const int filled = static_cast<int>(width * static_cast<double>(done) / total);
  std::string bar(filled, '#');
  bar.resize(width, '.');
  const double rate = elapsed > 0 ? done / elapsed : 0.0;
  std::fprintf(stderr, "\r%s [%s] %d/%d  %.1f/s", label_.c_str(), bar.c_str(), done, total, rate);
  std::fflush(stderr);
  drawn_ = true;
}

}  // namespace wheelsight::tools
