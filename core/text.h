// Text from the input, made safe to show in a message.
#pragma once

#include <string>
#include <string_view>

namespace wheelsight::core {

// `text` with every byte that could garble a terminal or a log written as the
// four characters \xNN (two lower-case hex digits): control characters (C0,
// including ESC and line breaks; DEL; the C1 controls U+0080..U+009F, which
// some terminals read as escape sequences) and bytes that are not part of a
// valid UTF-8 sequence (stray continuation bytes, truncated and overlong
// sequences, surrogates, code points above U+10FFFF). Printable ASCII and
// valid UTF-8 such as "°" stay as they are. The result is one line of valid
// UTF-8, and escaping it again changes nothing.
std::string EscapeForMessage(std::string_view text);

}  // namespace wheelsight::core
