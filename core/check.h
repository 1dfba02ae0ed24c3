// Error conventions.
//
// InputError: something the user gave us (a file, a flag, a config) is wrong.
// Its message is one line that names the file or field and the rule broken;
// the CLI prints it and exits non-zero. WS_CHECK: a programmer contract.
#pragma once

#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>

#include "core/text.h"

namespace wheelsight::core {

// The message quotes the input, so it is escaped here (EscapeForMessage):
// whatever bytes a file or a flag holds, what() is one line of valid UTF-8
// without control characters.
class InputError : public std::runtime_error {
 public:
  explicit InputError(const std::string& message) : std::runtime_error(EscapeForMessage(message)) {}
};

// Formats "<where>: <what>" as the one-line error for user input.
[[noreturn]] inline void ThrowInputError(const std::string& where, const std::string& what) {
  throw InputError(where + ": " + what);
}

// The errors of the fields of one input (a record of a file, a structure, a
// sensor's options), all named the same way; a call throws InputError
//   InputErrorAt(where)(field, rule)          "<where>: <field>: <rule>"
//   InputErrorAt::Member(where)(field, rule)  "<where>.<field>: <rule>"
//   InputErrorAt::Option(where)(key, rule)    "<where> option '<key>': <rule>"
class InputErrorAt {
 public:
  explicit InputErrorAt(const std::string& where) : InputErrorAt(where + ": ", "") {}
  static InputErrorAt Member(const std::string& where) { return InputErrorAt(where + ".", ""); }
  static InputErrorAt Option(const std::string& where) { return InputErrorAt(where + " option '", "'"); }

  [[noreturn]] void operator()(const std::string& field, const std::string& rule) const {
    ThrowInputError(before_field_ + field + after_field_, rule);
  }

 private:
  InputErrorAt(std::string before_field, std::string after_field)
      : before_field_(std::move(before_field)), after_field_(std::move(after_field)) {}
  std::string before_field_, after_field_;
};

// The refusal of an `Options::Check(std::string* why)`: stores `reason` in
// *why (when why is not null) and returns false, so that a check reads
//   if (!(cell_size_m > 0.0)) return Fail(why, "obstacles.cell_size_m must be > 0");
inline bool Fail(std::string* why, const std::string& reason) {
  if (why) *why = reason;
  return false;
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
