#include "core/check.h"

#include <cstdio>
#include <cstdlib>

namespace wheelsight::core::internal {

void CheckFailed(const char* file, int line, const char* condition, const std::string& message) {
  std::fprintf(stderr, "internal error: %s:%d: check failed: %s %s\n", file, line, condition,
               message.c_str());
  std::abort();
}

}  // namespace wheelsight::core::internal
