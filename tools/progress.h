// A progress bar on stderr for long runs: drawn only on a TTY and not with --quiet.
#pragma once

#include <chrono>
#include <string>

namespace wheelsight::tools {

class ProgressBar {
 public:
  ProgressBar(std::string label, bool quiet);
  ~ProgressBar();
  void Update(int done, int total);

 private:
  std::string label_;
  bool enabled_;
  bool drawn_ = false;
  std::chrono::steady_clock::time_point start_, last_;
};

}  // namespace wheelsight::tools
