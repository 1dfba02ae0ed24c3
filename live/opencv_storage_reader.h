// A strict, bounded reader of the small part of cv::FileStorage's formats that
// calibration files use, so that no outside byte reaches OpenCV's own YAML/XML
// parsers (OpenCV 4.6's YAML parser hangs on some plain-ASCII input:
// fuzz_stereo_calib timeout-efe09880, docs/hardening.md).
//
// YAML (what cv::FileStorage writes to a .yml/.yaml file):
//   %YAML:1.0            (or "%YAML 1.0"; required, as OpenCV requires it)
//   ---
//   key: 640             a scalar: one word (a number, or e.g. `d`)
//   key: [ 640, 480 ]    a flow list of scalars, possibly over several lines
//                        (continuation lines indented)
//   key: !!opencv-matrix a matrix: indented `rows:`, `cols:`, `dt:` scalars
//      rows: 3           and `data: [ ... ]` (a flow list, possibly over
//      cols: 3           several lines); every field exactly once
//      dt: d
//      data: [ 1., 0., 0., 0., 1., 0.,
//          0., 0., 1. ]
//   # comments (a '#' at the start of a line or after a blank), blank lines,
//   and an optional `...` end-of-document line.
// XML (what cv::FileStorage writes to a .xml file):
//   <?xml version="1.0"?>  (optional) <opencv_storage> ... </opencv_storage>
//   holding <key>640</key>, <key>640 480</key> (a list: several words) and
//   <key type_id="opencv-matrix"><rows>..</rows><cols>..</cols><dt>..</dt>
//   <data>1. 0. ...</data></key>; <!-- comments -->.
// Everything else is refused with core::InputError "<file>: line N: key 'K':
// <rule>": a second document, nested maps or lists, other type tags or
// attributes, quoted strings, anchors, XML entities, duplicate keys or
// fields, tabs in YAML indentation. JSON (a file starting with '{') is
// refused: no calibration file of ours needs it.
//
// The reader is a single forward pass over the text (no recursion; lists and
// matrices hold at most kMaxStorageListElements elements): linear time and
// memory in the file size.
#pragma once

#include <opencv2/core.hpp>
#include <string>
#include <string_view>
#include <vector>

namespace wheelsight::live {

inline constexpr size_t kMaxStorageListElements = 4096;

struct StorageToken {
  std::string text;
  int line = 0;
};

struct StorageEntry {
  enum class Kind { kScalar, kList, kMatrix };
  std::string key;
  int line = 0;  // where the key is
  Kind kind = Kind::kScalar;
  std::vector<StorageToken> values;  // kScalar: one; kList: the elements; kMatrix: the data
  StorageToken rows, cols, dt;       // kMatrix only
  int data_line = 0;                 // kMatrix only: where `data` is
};

struct StorageFile {
  std::string format;  // "YAML" or "XML"
  std::vector<StorageEntry> entries;  // top level, in file order, keys unique
};

// Parses `text` (the content of `path`, which only names it in errors).
StorageFile ParseOpenCvStorage(const std::string& path, std::string_view text);

// The top-level entry called `key`, or nullptr.
const StorageEntry* FindStorageEntry(const StorageFile& file, const std::string& key);

// Throws core::InputError "<path>: line <line>: key '<key>': <what>" (the line
// part left out when line <= 0, the key part when key is empty).
[[noreturn]] void ThrowStorageError(const std::string& path, int line, const std::string& key, const std::string& what);

// A decimal integer of at most 9 digits ("640", "-3"; no leading zeros, which
// OpenCV would read as octal, no fraction or exponent); false otherwise.
bool ParseStorageInt(std::string_view text, int* value);

// A decimal number ("5.1234567890123446e+02", "0.", "-.5", "1e-3") or one
// of OpenCV's ".Nan", ".Inf", "-.Inf"; false for anything else, including
// numbers beyond double range and integers with leading zeros.
bool ParseStorageNumber(std::string_view text, double* value);

// An entry's matrix as CV_64F rows x cols (the data row-major, as OpenCV
// stores it): rows and cols in 1..16, dt `d` (double) or `f` (float: each
// value rounded to float, as OpenCV would load it), rows x cols finite
// numbers. InputError naming the file, line and key otherwise.
cv::Mat StorageMatrix(const std::string& path, const StorageEntry& entry);

}  // namespace wheelsight::live
