// Error conventions.
//
// InputError: something the user gave us (a file, a flag, a config) is wrong.
// Its message is one line that names the file or field and the rule broken;
// the CLI prints it and exits non-zero. WS_CHECK: a programmer contract.
#pragma once

#include <sstream>
#include <stdexcept>
#include <string>

namespace wheelsight::core {

class InputError : public std::runtime_error {
 public:
  explicit InputError(const std::string& message) : std::runtime_error(message) {}
};

// Formats "<where>: <what>" as the one-line error for user input.
[[noreturn]] inline void ThrowInputError(const std::string& where, const std::string& what) {
  throw InputError(where + ": " + what);
}

namespace internal {
[[noreturn]] void CheckFailed(const char* file, int line, const char* condition,
                              const std::string& message);
}  // namespace internal

}  // namespace wheelsight::core

// Programmer contract: aborts with file, line, condition and message.
#define WS_CHECK(condition, ...)                                                  \
  do {                                                                            \
    if (!(condition)) {                                                           \
      std::ostringstream ws_check_stream_;                                        \
      ws_check_stream_ << "" __VA_ARGS__;                                         \
      ::wheelsight::core::internal::CheckFailed(__FILE__, __LINE__, #condition,   \
                                                ws_check_stream_.str());          \
    }                                                                             \
  } while (false)
