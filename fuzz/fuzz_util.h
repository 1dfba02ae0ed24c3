// Shared plumbing for the libFuzzer harnesses (see docs/hardening.md).
//
// Readers that take paths get the input bytes written to files in one
// private temporary folder per fuzzing process (reused every iteration:
// each write truncates). core::InputError is the normal outcome for bad
// bytes; every other exception escapes the harness and aborts, which
// libFuzzer reports as a crash, as it does for ASan/UBSan reports, leaks,
// timeouts and the rss limit.
#pragma once

#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "core/check.h"

namespace wheelsight::fuzz {

// The folder, created on first use and removed at exit.
inline const std::filesystem::path& WorkDir() {
  static const std::filesystem::path dir = [] {
    std::string pattern = (std::filesystem::temp_directory_path() / "ws_fuzz_XXXXXX").string();
    if (mkdtemp(pattern.data()) == nullptr) std::abort();
    static std::string to_remove;
    to_remove = pattern;
    std::atexit([] {
      std::error_code ec;
      std::filesystem::remove_all(to_remove, ec);
    });
    return std::filesystem::path(pattern);
  }();
  return dir;
}

// Writes `bytes` to WorkDir()/name (truncating) and returns the path.
inline std::string WriteInput(const std::string& name, std::string_view bytes) {
  const std::filesystem::path path = WorkDir() / name;
  std::filesystem::create_directories(path.parent_path());
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  if (!out) std::abort();
  return path.string();
}

// Removes WorkDir()/name if present (a part the input did not supply).
inline void RemoveInput(const std::string& name) {
  std::error_code ec;
  std::filesystem::remove_all(WorkDir() / name, ec);
}

// Inputs that hold several files separate them with this line.
inline constexpr std::string_view kPartSeparator = "\n--8<--\n";

inline std::vector<std::string_view> SplitParts(const uint8_t* data, size_t size, size_t max_parts) {
  std::string_view rest(reinterpret_cast<const char*>(data), size);
  std::vector<std::string_view> parts;
  while (parts.size() + 1 < max_parts) {
    const size_t at = rest.find(kPartSeparator);
    if (at == std::string_view::npos) break;
    parts.push_back(rest.substr(0, at));
    rest.remove_prefix(at + kPartSeparator.size());
  }
  parts.push_back(rest);
  return parts;
}

// Writes parts[i] as names[i]; names beyond the parts are removed.
inline void WriteParts(const std::vector<std::string_view>& parts, const std::vector<std::string>& names) {
  for (size_t i = 0; i < names.size(); ++i) {
    if (i < parts.size()) {
      WriteInput(names[i], parts[i]);
    } else {
      RemoveInput(names[i]);
    }
  }
}

// Runs `body`; InputError is the documented refusal and is swallowed.
template <typename Body>
int RunAcceptingInputError(Body&& body) {
  try {
    body();
  } catch (const core::InputError& e) {
    // Refused with a one-line error: the normal outcome for bad bytes. A
    // multi-line or empty message breaks the CLI's one-line contract.
    const std::string_view message = e.what();
    static const bool verbose = std::getenv("WS_FUZZ_VERBOSE") != nullptr;  // print refusals (seed checks)
    if (verbose) std::fprintf(stderr, "InputError: %s\n", e.what());
    if (message.empty() || message.find('\n') != std::string_view::npos) {
      std::fprintf(stderr, "InputError message is not one line: '%s'\n", e.what());
      std::abort();
    }
  }
  return 0;
}

}  // namespace wheelsight::fuzz
