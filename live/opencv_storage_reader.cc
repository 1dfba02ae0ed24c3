#include "live/opencv_storage_reader.h"

#include <charconv>
#include <cmath>
#include <limits>
#include <map>
#include <system_error>

#include "core/check.h"

namespace wheelsight::live {

namespace {

bool IsBlank(char c) { return c == ' ' || c == '\t'; }
bool IsDigit(char c) { return c >= '0' && c <= '9'; }
bool IsNameStart(char c) { return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || c == '_'; }
bool IsNameChar(char c) { return IsNameStart(c) || IsDigit(c); }
// The characters of a scalar word: numbers, `.Inf`, `d`.
bool IsWordChar(char c) { return IsNameChar(c) || c == '.' || c == '+' || c == '-'; }

bool IsName(std::string_view s) {
  if (s.empty() || !IsNameStart(s[0])) return false;
  for (const char c : s) {
    if (!IsNameChar(c)) return false;
  }
  return true;
}

std::string_view Trim(std::string_view s) {
  while (!s.empty() && IsBlank(s.front())) s.remove_prefix(1);
  while (!s.empty() && IsBlank(s.back())) s.remove_suffix(1);
  return s;
}

// `s` quoted for an error message, cut to 40 characters.
std::string Quote(std::string_view s) {
  if (s.size() > 40) return "'" + std::string(s.substr(0, 40)) + "...'";
  return "'" + std::string(s) + "'";
}

bool StartsWith(std::string_view s, std::string_view prefix) { return s.substr(0, prefix.size()) == prefix; }

// ---- YAML ----------------------------------------------------------------

struct YamlLine {
  int number = 0;
  int indent = 0;
  std::string_view content;  // comment removed, trimmed, never empty
};

// The lines that hold something (blank and comment-only lines dropped).
std::vector<YamlLine> SplitYamlLines(const std::string& path, std::string_view text) {
  std::vector<YamlLine> lines;
  size_t start = 0;
  int number = 0;
  while (start < text.size()) {
    size_t end = text.find('\n', start);
    if (end == std::string_view::npos) end = text.size();
    std::string_view raw = text.substr(start, end - start);
    start = end + 1;
    ++number;
    if (!raw.empty() && raw.back() == '\r') raw.remove_suffix(1);
    size_t indent = 0;
    while (indent < raw.size() && raw[indent] == ' ') ++indent;
    // A '#' at the start or after a blank starts a comment.
    size_t cut = raw.size();
    for (size_t i = indent; i < raw.size(); ++i) {
      if (raw[i] == '#' && (i == 0 || IsBlank(raw[i - 1]))) {
        cut = i;
        break;
      }
    }
    const std::string_view kept = raw.substr(0, cut);
    for (const char c : kept) {
      if (static_cast<unsigned char>(c) < 0x20 && c != '\t') {
        ThrowStorageError(path, number, "", "control character in the text");
      }
    }
    const std::string_view content = Trim(kept.substr(indent));
    if (content.empty()) continue;
    if (kept[indent] == '\t') ThrowStorageError(path, number, "", "tab in the indentation (YAML indents with spaces)");
    lines.push_back({number, static_cast<int>(indent), content});
  }
  return lines;
}

// "name: rest" -> name and the trimmed rest; refuses anything else.
void SplitKeyValue(const std::string& path, const YamlLine& line, const std::string& parent, std::string_view* name,
                   std::string_view* rest) {
  const std::string_view s = line.content;
  const size_t colon = s.find(':');
  if (colon == std::string_view::npos) {
    ThrowStorageError(path, line.number, parent, "expected 'key: value', found " + Quote(s));
  }
  *name = s.substr(0, colon);
  if (!IsName(*name)) {
    ThrowStorageError(path, line.number, parent,
                      "bad key " + Quote(*name) + " (a key is letters, digits and '_', unquoted)");
  }
  const std::string_view after = s.substr(colon + 1);
  if (!after.empty() && !IsBlank(after[0])) {
    ThrowStorageError(path, line.number, std::string(*name), "expected ': ' (a blank after the colon)");
  }
  *rest = Trim(after);
}

StorageToken YamlScalar(const std::string& path, const YamlLine& line, const std::string& key,
                        std::string_view value) {
  if (value.empty()) {
    ThrowStorageError(path, line.number, key, "no value (a matrix needs the tag !!opencv-matrix)");
  }
  if (value[0] == '{') ThrowStorageError(path, line.number, key, "flow maps '{...}' are not supported");
  if (value[0] == '"' || value[0] == '\'') ThrowStorageError(path, line.number, key, "quoted strings are not supported");
  if (value[0] == '!') {
    ThrowStorageError(path, line.number, key, "unsupported type tag " + Quote(value) + " (only !!opencv-matrix)");
  }
  for (const char c : value) {
    if (!IsWordChar(c)) {
      ThrowStorageError(path, line.number, key, "value " + Quote(value) + " is not a number or a single word");
    }
  }
  return {std::string(value), line.number};
}

// A flow list starting at lines[*i] with `first` (which begins with '['),
// continued on the following lines while they are indented more than
// `parent_indent`. Leaves *i on the line after the closing ']'.
std::vector<StorageToken> YamlFlowList(const std::string& path, const std::vector<YamlLine>& lines, size_t* i,
                                       int parent_indent, const std::string& key, std::string_view first) {
  const int start_line = lines[*i].number;
  std::vector<StorageToken> tokens;
  std::string current;
  int current_line = 0;
  bool word_ended = false;   // a blank followed the current word
  bool after_comma = false;  // an element must follow
  bool closed = false;
  std::string_view view = first.substr(1);
  int line = start_line;
  auto finish = [&](bool need_element) {
    if (current.empty()) {
      if (need_element) ThrowStorageError(path, line, key, "empty element in the list");
      return;
    }
    if (tokens.size() >= kMaxStorageListElements) {
      ThrowStorageError(path, line, key, "list of more than " + std::to_string(kMaxStorageListElements) + " elements");
    }
    for (const char c : current) {
      if (!IsWordChar(c)) {
        ThrowStorageError(path, current_line, key, "list element " + Quote(current) + " is not a number or a single word");
      }
    }
    tokens.push_back({current, current_line});
    current.clear();
    word_ended = false;
  };
  while (true) {
    for (const char c : view) {
      if (closed) ThrowStorageError(path, line, key, "text after the list's closing ']'");
      if (c == ']') {
        finish(after_comma);
        closed = true;
      } else if (c == ',') {
        finish(true);
        after_comma = true;
      } else if (c == '[' || c == '{') {
        ThrowStorageError(path, line, key, "nested lists or maps are not supported");
      } else if (c == '"' || c == '\'') {
        ThrowStorageError(path, line, key, "quoted strings are not supported");
      } else if (IsBlank(c)) {
        if (!current.empty()) word_ended = true;
      } else {
        if (word_ended) ThrowStorageError(path, line, key, "missing ',' between list elements");
        if (current.empty()) current_line = line;
        current.push_back(c);
        after_comma = false;
        if (current.size() > 256) ThrowStorageError(path, line, key, "list element longer than 256 characters");
      }
    }
    ++*i;
    if (closed) return tokens;
    if (!current.empty()) word_ended = true;  // a line break separates like a blank
    if (*i >= lines.size() || lines[*i].indent <= parent_indent) {
      ThrowStorageError(path, start_line, key, "list not closed with ']'");
    }
    view = lines[*i].content;
    line = lines[*i].number;
  }
}

StorageFile ParseYaml(const std::string& path, std::string_view text) {
  const std::vector<YamlLine> lines = SplitYamlLines(path, text);
  if (lines.empty()) ThrowStorageError(path, 0, "", "empty file: not an OpenCV YAML calibration");
  if (lines[0].indent != 0 || (lines[0].content != "%YAML:1.0" && lines[0].content != "%YAML 1.0")) {
    ThrowStorageError(path, lines[0].number, "",
                      "expected the header '%YAML:1.0' (an OpenCV FileStorage YAML file), found " +
                          Quote(lines[0].content));
  }
  if (lines.size() < 2 || lines[1].indent != 0 || lines[1].content != "---") {
    ThrowStorageError(path, lines.size() < 2 ? lines[0].number : lines[1].number, "",
                      "expected '---' on the line after the %YAML:1.0 header");
  }
  StorageFile file;
  file.format = "YAML";
  std::map<std::string, int, std::less<>> seen;  // key -> line
  size_t i = 2;
  while (i < lines.size()) {
    const YamlLine& line = lines[i];
    if (line.indent != 0) {
      ThrowStorageError(path, line.number, file.entries.empty() ? "" : file.entries.back().key,
                        "unexpected indented line " + Quote(line.content));
    }
    if (line.content == "...") {
      if (i + 1 < lines.size()) {
        ThrowStorageError(path, lines[i + 1].number, "", "text after the end of the document ('...')");
      }
      break;
    }
    if (StartsWith(line.content, "---")) ThrowStorageError(path, line.number, "", "a second YAML document is not supported");
    if (line.content[0] == '%') ThrowStorageError(path, line.number, "", "a directive inside the document");
    if (line.content[0] == '-') {
      ThrowStorageError(path, line.number, "", "the top level must be 'key: value' lines, not a list");
    }
    std::string_view name, rest;
    SplitKeyValue(path, line, "", &name, &rest);
    StorageEntry entry;
    entry.key = std::string(name);
    entry.line = line.number;
    if (const auto it = seen.find(entry.key); it != seen.end()) {
      ThrowStorageError(path, line.number, entry.key, "duplicate key (first at line " + std::to_string(it->second) + ")");
    }
    seen.emplace(entry.key, line.number);
    if (rest == "!!opencv-matrix") {
      entry.kind = StorageEntry::Kind::kMatrix;
      ++i;
      int field_indent = -1;
      std::map<std::string, int, std::less<>> fields;
      while (i < lines.size() && lines[i].indent > 0) {
        const YamlLine& field_line = lines[i];
        if (field_indent < 0) field_indent = field_line.indent;
        if (field_line.indent != field_indent) {
          ThrowStorageError(path, field_line.number, entry.key,
                            "matrix fields must line up (the first is indented " + std::to_string(field_indent) +
                                " spaces)");
        }
        std::string_view field, value;
        SplitKeyValue(path, field_line, entry.key, &field, &value);
        if (field != "rows" && field != "cols" && field != "dt" && field != "data") {
          ThrowStorageError(path, field_line.number, entry.key,
                            "unknown matrix field " + Quote(field) + " (rows, cols, dt, data)");
        }
        if (const auto it = fields.find(field); it != fields.end()) {
          ThrowStorageError(path, field_line.number, entry.key,
                            "duplicate matrix field '" + std::string(field) + "' (first at line " +
                                std::to_string(it->second) + ")");
        }
        fields.emplace(std::string(field), field_line.number);
        if (field == "data") {
          if (value.empty() || value[0] != '[') {
            ThrowStorageError(path, field_line.number, entry.key, "data must be a list [ ... ]");
          }
          entry.data_line = field_line.number;
          entry.values = YamlFlowList(path, lines, &i, field_indent, entry.key, value);
        } else {
          (field == "rows" ? entry.rows : field == "cols" ? entry.cols : entry.dt) =
              YamlScalar(path, field_line, entry.key, value);
          ++i;
        }
      }
      for (const char* field : {"rows", "cols", "dt", "data"}) {
        if (!fields.count(field)) {
          ThrowStorageError(path, entry.line, entry.key, std::string("matrix without '") + field + "'");
        }
      }
    } else if (!rest.empty() && rest[0] == '[') {
      entry.kind = StorageEntry::Kind::kList;
      entry.values = YamlFlowList(path, lines, &i, 0, entry.key, rest);
    } else {
      entry.kind = StorageEntry::Kind::kScalar;
      entry.values.push_back(YamlScalar(path, line, entry.key, rest));
      ++i;
    }
    file.entries.push_back(std::move(entry));
  }
  return file;
}

// ---- XML -----------------------------------------------------------------

class XmlCursor {
 public:
  XmlCursor(const std::string& path, std::string_view text) : path_(path), text_(text) {}

  bool AtEnd() const { return pos_ >= text_.size(); }
  int line() const { return line_; }
  bool LookingAt(std::string_view s) const { return StartsWith(text_.substr(pos_), s); }
  char Peek() const { return AtEnd() ? '\0' : text_[pos_]; }

  void Advance(size_t n) {
    for (size_t k = 0; k < n && pos_ < text_.size(); ++k) {
      if (text_[pos_] == '\n') ++line_;
      ++pos_;
    }
  }

  // Skips white space and <!-- comments -->.
  void SkipSpaceAndComments() {
    while (!AtEnd()) {
      const char c = text_[pos_];
      if (c == ' ' || c == '\t' || c == '\r' || c == '\n') {
        Advance(1);
      } else if (LookingAt("<!--")) {
        const int start = line_;
        const size_t end = text_.find("-->", pos_ + 4);
        if (end == std::string_view::npos) ThrowStorageError(path_, start, "", "comment '<!--' not closed");
        Advance(end + 3 - pos_);
      } else {
        return;
      }
    }
  }

  // "<name attr="v" ...>" -> name; sets *matrix when type_id="opencv-matrix".
  std::string StartTag(const std::string& parent, bool attributes_allowed, bool* matrix) {
    const int start = line_;
    if (Peek() != '<') ThrowStorageError(path_, start, parent, "expected an element '<key>', found text");
    Advance(1);
    std::string name;
    while (!AtEnd() && IsNameChar(Peek()) && name.size() <= 64) {
      name.push_back(Peek());
      Advance(1);
    }
    if (!IsName(name) || name.size() > 64) {
      ThrowStorageError(path_, start, parent, "bad element name (letters, digits and '_')");
    }
    if (matrix != nullptr) *matrix = false;
    // Errors inside a matrix name the matrix; at the top level, the element.
    const std::string& key = parent.empty() ? name : parent;
    bool had_attribute = false;
    while (true) {
      const bool blank = !AtEnd() && (Peek() == ' ' || Peek() == '\t' || Peek() == '\r' || Peek() == '\n');
      while (!AtEnd() && (Peek() == ' ' || Peek() == '\t' || Peek() == '\r' || Peek() == '\n')) Advance(1);
      if (AtEnd()) ThrowStorageError(path_, start, key, "element '<" + name + "' not closed with '>'");
      if (Peek() == '>') {
        Advance(1);
        return name;
      }
      if (LookingAt("/>")) ThrowStorageError(path_, line_, key, "empty element <" + name + "/>");
      if (!attributes_allowed) {
        ThrowStorageError(path_, line_, key,
                          "element <" + name + "> inside a matrix takes no attributes (rows, cols, dt, data)");
      }
      if (!blank || had_attribute) {
        ThrowStorageError(path_, line_, key, "unexpected text in <" + name + "> (only type_id=\"opencv-matrix\")");
      }
      const bool type_id = LookingAt("type_id=\"opencv-matrix\"") || LookingAt("type_id='opencv-matrix'");
      if (!type_id) ThrowStorageError(path_, line_, key, "unsupported attribute (only type_id=\"opencv-matrix\")");
      Advance(std::string_view("type_id=\"opencv-matrix\"").size());
      had_attribute = true;
      if (matrix != nullptr) *matrix = true;
    }
  }

  // "</name>".
  void EndTag(const std::string& name, const std::string& key) {
    const std::string tag = "</" + name + ">";
    if (!LookingAt(tag)) ThrowStorageError(path_, line_, key, "expected '" + tag + "'");
    Advance(tag.size());
  }

  // The words of the text up to the next '<'.
  std::vector<StorageToken> Words(const std::string& key) {
    std::vector<StorageToken> words;
    while (!AtEnd() && Peek() != '<') {
      const char c = Peek();
      if (c == ' ' || c == '\t' || c == '\r' || c == '\n') {
        Advance(1);
        continue;
      }
      if (c == '&') ThrowStorageError(path_, line_, key, "XML entities ('&...;') are not supported");
      StorageToken word{"", line_};
      while (!AtEnd() && IsWordChar(Peek())) {
        word.text.push_back(Peek());
        Advance(1);
        if (word.text.size() > 256) ThrowStorageError(path_, word.line, key, "value longer than 256 characters");
      }
      if (word.text.empty() || (!AtEnd() && Peek() != '<' && Peek() != ' ' && Peek() != '\t' && Peek() != '\r' &&
                                Peek() != '\n')) {
        ThrowStorageError(path_, line_, key, "value is not a number or a single word");
      }
      if (words.size() >= kMaxStorageListElements) {
        ThrowStorageError(path_, line_, key, "more than " + std::to_string(kMaxStorageListElements) + " values");
      }
      words.push_back(std::move(word));
    }
    return words;
  }

 private:
  const std::string& path_;
  std::string_view text_;
  size_t pos_ = 0;
  int line_ = 1;
};

StorageFile ParseXml(const std::string& path, std::string_view text) {
  XmlCursor in(path, text);
  in.SkipSpaceAndComments();
  if (in.LookingAt("<?xml")) {
    const int start = in.line();
    const size_t end = text.find("?>");
    if (end == std::string_view::npos) ThrowStorageError(path, start, "", "'<?xml' declaration not closed with '?>'");
    while (!in.AtEnd() && !in.LookingAt("?>")) in.Advance(1);
    in.Advance(2);
    in.SkipSpaceAndComments();
  }
  if (!in.LookingAt("<opencv_storage>")) {
    ThrowStorageError(path, in.line(), "", "expected '<opencv_storage>' (an OpenCV FileStorage XML file)");
  }
  in.Advance(std::string_view("<opencv_storage>").size());
  StorageFile file;
  file.format = "XML";
  std::map<std::string, int, std::less<>> seen;
  while (true) {
    in.SkipSpaceAndComments();
    if (in.AtEnd()) ThrowStorageError(path, in.line(), "", "missing '</opencv_storage>'");
    if (in.LookingAt("</opencv_storage>")) {
      in.Advance(std::string_view("</opencv_storage>").size());
      in.SkipSpaceAndComments();
      if (!in.AtEnd()) ThrowStorageError(path, in.line(), "", "text after '</opencv_storage>'");
      break;
    }
    StorageEntry entry;
    entry.line = in.line();
    bool matrix = false;
    entry.key = in.StartTag("", true, &matrix);
    if (const auto it = seen.find(entry.key); it != seen.end()) {
      ThrowStorageError(path, entry.line, entry.key, "duplicate key (first at line " + std::to_string(it->second) + ")");
    }
    seen.emplace(entry.key, entry.line);
    if (matrix) {
      entry.kind = StorageEntry::Kind::kMatrix;
      std::map<std::string, int, std::less<>> fields;
      while (true) {
        in.SkipSpaceAndComments();
        if (in.AtEnd()) ThrowStorageError(path, entry.line, entry.key, "element not closed");
        if (in.LookingAt("</")) {
          in.EndTag(entry.key, entry.key);
          break;
        }
        const int field_line = in.line();
        const std::string field = in.StartTag(entry.key, false, nullptr);
        if (field != "rows" && field != "cols" && field != "dt" && field != "data") {
          ThrowStorageError(path, field_line, entry.key, "unknown matrix field " + Quote(field) + " (rows, cols, dt, data)");
        }
        if (const auto it = fields.find(field); it != fields.end()) {
          ThrowStorageError(path, field_line, entry.key,
                            "duplicate matrix field '" + field + "' (first at line " + std::to_string(it->second) + ")");
        }
        fields.emplace(field, field_line);
        std::vector<StorageToken> words = in.Words(entry.key);
        in.EndTag(field, entry.key);
        if (field == "data") {
          entry.data_line = field_line;
          entry.values = std::move(words);
        } else {
          if (words.size() != 1) ThrowStorageError(path, field_line, entry.key, field + " must be a single value");
          (field == "rows" ? entry.rows : field == "cols" ? entry.cols : entry.dt) = std::move(words[0]);
        }
      }
      for (const char* field : {"rows", "cols", "dt", "data"}) {
        if (!fields.count(field)) {
          ThrowStorageError(path, entry.line, entry.key, std::string("matrix without '") + field + "'");
        }
      }
    } else {
      entry.values = in.Words(entry.key);
      if (in.LookingAt("<") && !in.LookingAt("</")) {
        ThrowStorageError(path, in.line(), entry.key,
                          "nested elements are supported only in type_id=\"opencv-matrix\" elements");
      }
      in.EndTag(entry.key, entry.key);
      if (entry.values.empty()) ThrowStorageError(path, entry.line, entry.key, "empty value");
      entry.kind = entry.values.size() == 1 ? StorageEntry::Kind::kScalar : StorageEntry::Kind::kList;
    }
    file.entries.push_back(std::move(entry));
  }
  return file;
}

}  // namespace

void ThrowStorageError(const std::string& path, int line, const std::string& key, const std::string& what) {
  std::string where;
  if (line > 0) where = "line " + std::to_string(line) + ": ";
  if (!key.empty()) where += "key '" + key + "': ";
  core::ThrowInputError(path, where + what);
}

StorageFile ParseOpenCvStorage(const std::string& path, std::string_view text) {
  size_t first = 0;
  int line = 1;
  while (first < text.size() && (text[first] == ' ' || text[first] == '\t' || text[first] == '\r' || text[first] == '\n')) {
    if (text[first] == '\n') ++line;
    ++first;
  }
  if (first < text.size() && text[first] == '<') return ParseXml(path, text);
  if (first < text.size() && text[first] == '{') {
    ThrowStorageError(path, line, "",
                      "JSON calibration files are not supported; write it as YAML (cv::FileStorage to a .yml "
                      "file) or XML");
  }
  return ParseYaml(path, text);
}

const StorageEntry* FindStorageEntry(const StorageFile& file, const std::string& key) {
  for (const StorageEntry& entry : file.entries) {
    if (entry.key == key) return &entry;
  }
  return nullptr;
}

namespace {

// Leading zeros on an integer ("0640"): OpenCV reads them as octal.
bool HasLeadingZero(std::string_view digits) { return digits.size() > 1 && digits[0] == '0' && IsDigit(digits[1]); }

}  // namespace

bool ParseStorageInt(std::string_view text, int* value) {
  std::string_view digits = text;
  bool negative = false;
  if (!digits.empty() && (digits[0] == '+' || digits[0] == '-')) {
    negative = digits[0] == '-';
    digits.remove_prefix(1);
  }
  if (digits.empty() || digits.size() > 9 || HasLeadingZero(digits)) return false;
  int v = 0;
  for (const char c : digits) {
    if (!IsDigit(c)) return false;
    v = v * 10 + (c - '0');
  }
  *value = negative ? -v : v;
  return true;
}

bool ParseStorageNumber(std::string_view text, double* value) {
  if (text.size() > 64) return false;
  std::string_view s = text;
  bool negative = false;
  if (!s.empty() && (s[0] == '+' || s[0] == '-')) {
    negative = s[0] == '-';
    s.remove_prefix(1);
  }
  if (s == ".nan" || s == ".NaN" || s == ".Nan" || s == ".NAN") {
    *value = std::numeric_limits<double>::quiet_NaN();
    return true;
  }
  if (s == ".inf" || s == ".Inf" || s == ".INF") {
    *value = negative ? -std::numeric_limits<double>::infinity() : std::numeric_limits<double>::infinity();
    return true;
  }
  // digits [. digits] | . digits, then an optional exponent.
  size_t i = 0;
  const size_t int_start = i;
  while (i < s.size() && IsDigit(s[i])) ++i;
  const size_t int_digits = i - int_start;
  size_t frac_digits = 0;
  bool has_point = false;
  if (i < s.size() && s[i] == '.') {
    has_point = true;
    ++i;
    while (i < s.size() && IsDigit(s[i])) {
      ++i;
      ++frac_digits;
    }
  }
  if (int_digits == 0 && frac_digits == 0) return false;
  bool has_exponent = false;
  if (i < s.size() && (s[i] == 'e' || s[i] == 'E')) {
    has_exponent = true;
    ++i;
    if (i < s.size() && (s[i] == '+' || s[i] == '-')) ++i;
    size_t exp_digits = 0;
    while (i < s.size() && IsDigit(s[i])) {
      ++i;
      ++exp_digits;
    }
    if (exp_digits == 0) return false;
  }
  if (i != s.size()) return false;
  if (!has_point && !has_exponent && HasLeadingZero(s)) return false;
  double v = 0.0;
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec != std::errc() || end != s.data() + s.size()) return false;  // out of double range, among others
  *value = negative ? -v : v;
  return true;
}

cv::Mat StorageMatrix(const std::string& path, const StorageEntry& entry) {
  if (entry.kind != StorageEntry::Kind::kMatrix) {
    ThrowStorageError(path, entry.line, entry.key, "not a matrix (!!opencv-matrix)");
  }
  int size[2] = {0, 0};
  const StorageToken* fields[2] = {&entry.rows, &entry.cols};
  for (int k = 0; k < 2; ++k) {
    if (!ParseStorageInt(fields[k]->text, &size[k]) || size[k] < 1 || size[k] > 16) {
      ThrowStorageError(path, fields[k]->line, entry.key,
                        std::string(k == 0 ? "rows" : "cols") + " must be an integer in 1..16, not " +
                            Quote(fields[k]->text));
    }
  }
  if (entry.dt.text != "d" && entry.dt.text != "f") {
    ThrowStorageError(path, entry.dt.line, entry.key,
                      "dt " + Quote(entry.dt.text) + " not supported (d for double or f for float)");
  }
  const size_t count = static_cast<size_t>(size[0]) * static_cast<size_t>(size[1]);
  if (entry.values.size() != count) {
    ThrowStorageError(path, entry.data_line, entry.key,
                      "data has " + std::to_string(entry.values.size()) + " numbers, rows x cols = " +
                          std::to_string(size[0]) + " x " + std::to_string(size[1]) + " = " + std::to_string(count));
  }
  cv::Mat m(size[0], size[1], CV_64F);
  for (size_t k = 0; k < count; ++k) {
    const StorageToken& token = entry.values[k];
    double v = 0.0;
    if (!ParseStorageNumber(token.text, &v)) {
      ThrowStorageError(path, token.line, entry.key,
                        "data element " + std::to_string(k + 1) + " " + Quote(token.text) +
                            " is not a number (decimal, within double range)");
    }
    if (entry.dt.text == "f") {
      // Loaded as float, as OpenCV would (beyond float range is +-inf).
      v = std::fabs(v) > std::numeric_limits<float>::max() ? std::copysign(std::numeric_limits<double>::infinity(), v)
                                                            : static_cast<double>(static_cast<float>(v));
    }
    if (!std::isfinite(v)) {
      ThrowStorageError(path, token.line, entry.key,
                        "data element " + std::to_string(k + 1) + " " + Quote(token.text) + " is not finite");
    }
    m.at<double>(static_cast<int>(k / size[1]), static_cast<int>(k % size[1])) = v;
  }
  return m;
}

}  // namespace wheelsight::live
