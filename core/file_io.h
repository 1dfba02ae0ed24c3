// Whole-file text I/O shared by every writer of a sequence, detections, metrics
// and reports: read a file in one go, and write one so that a reader never sees
// a half-written file (write `path.tmp`, then rename over `path`).
#pragma once

#include <nlohmann/json_fwd.hpp>
#include <string>

namespace wheelsight::core {

// The file's bytes. Throws InputError("<path>: cannot open for reading").
std::string ReadTextFile(const std::string& path);
// The file parsed as JSON. Throws InputError naming the file when it cannot
// be read or is not valid JSON.
nlohmann::json ReadJsonFile(const std::string& path);

// Writes `text` to `path` atomically: the parent folder is created if needed,
// the bytes go to `path + ".tmp"` which is then renamed over `path`. Throws
// InputError naming the file when it cannot be opened, written or renamed; on
// failure `path` keeps its previous content (or stays absent).
void WriteTextFileAtomic(const std::string& path, const std::string& text);

}  // namespace wheelsight::core
