// A scratch folder under the system's temporary directory, named after the
// command and the process, created at construction and removed with
// everything in it when it goes out of scope (an error or not).
#pragma once

#include <unistd.h>

#include <filesystem>
#include <string>

namespace wheelsight::tools {

class ScratchDir {
 public:
  explicit ScratchDir(const std::string& command)
      : path_(std::filesystem::temp_directory_path() / ("wheelsight-" + command + "-" + std::to_string(::getpid()))) {
    std::filesystem::create_directories(path_);
  }
  ~ScratchDir() {
    std::error_code ignored;
    std::filesystem::remove_all(path_, ignored);
  }
  ScratchDir(const ScratchDir&) = delete;
  ScratchDir& operator=(const ScratchDir&) = delete;
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
};

}  // namespace wheelsight::tools
