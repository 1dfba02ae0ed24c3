#include "jobs/merge.h"

#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "core/check.h"
#include "jobs/study.h"
#include "jobs/suite.h"

namespace wheelsight::jobs {
namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

json ReadJson(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) core::ThrowInputError(path.string(), "not found (not a finished suite or study shard folder?)");
  try {
    return json::parse(in);
  } catch (const json::exception& e) {
    core::ThrowInputError(path.string(), std::string("invalid JSON: ") + e.what());
  }
}

struct ShardInput {
  std::string dir;
  json summary;
};

}  // namespace

MergeResult MergeShards(const std::vector<std::string>& shard_dirs, const std::string& out_dir) {
  if (shard_dirs.empty()) core::ThrowInputError("merge", "no shard folder given");
  if (out_dir.empty()) core::ThrowInputError("--out", "an output folder is required");

  // Read and check every input before writing anything.
  std::vector<ShardInput> shards;
  std::string kind;
  for (const std::string& dir : shard_dirs) {
    const bool suite = fs::exists(fs::path(dir) / "summary.json");
    const bool study = fs::exists(fs::path(dir) / "study.json");
    if (suite == study) {
      core::ThrowInputError(dir, suite ? "has both summary.json and study.json"
                                       : "has neither summary.json (suite) nor study.json (study)");
    }
    const std::string this_kind = suite ? "suite" : "study";
    const fs::path file = fs::path(dir) / (suite ? "summary.json" : "study.json");
    json summary = ReadJson(file);
    const std::string format = suite ? kSuiteFormat : kStudyFormat;
    if (!summary.is_object() || summary.value("format", "") != format || summary.value("kind", "") != this_kind ||
        !summary.contains("config") || !summary.contains("rows") || !summary["rows"].is_array()) {
      core::ThrowInputError(file.string(), "not a " + format + " file");
    }
    if (!kind.empty() && kind != this_kind) {
      core::ThrowInputError(dir, "is a " + this_kind + " but " + shards.front().dir + " is a " + kind);
    }
    kind = this_kind;
    shards.push_back({dir, std::move(summary)});
  }
  const json& config = shards.front().summary["config"];
  int count = 0;
  std::set<int> indices;
  for (const ShardInput& s : shards) {
    const std::string where = (fs::path(s.dir) / (kind == "suite" ? "summary.json" : "study.json")).string();
    if (s.summary["config"] != config) {
      core::ThrowInputError(where, "config differs from " + shards.front().dir + "'s: not shards of one run");
    }
    const json shard = s.summary.value("shard", json(nullptr));
    const int index = shard.is_object() ? shard.value("index", 0) : 1;
    const int n = shard.is_object() ? shard.value("count", 0) : 1;
    if (index < 1 || n < 1 || index > n) core::ThrowInputError(where, "shard: invalid index/count");
    if (count != 0 && n != count) {
      core::ThrowInputError(where, "shard count " + std::to_string(n) + " differs from " + std::to_string(count));
    }
    count = n;
    if (!indices.insert(index).second) {
      core::ThrowInputError(where, "shard " + std::to_string(index) + "/" + std::to_string(n) + " given twice");
    }
  }
  for (int i = 1; i <= count; ++i) {
    if (!indices.count(i)) {
      core::ThrowInputError("merge", "shard " + std::to_string(i) + "/" + std::to_string(count) + " is missing");
    }
  }
  // Rows by job id; every job of the config exactly once, in config order.
  std::map<std::string, std::pair<json, std::string>> rows_by_id;  // id -> (row, shard dir)
  for (const ShardInput& s : shards) {
    for (const json& row : s.summary["rows"]) {
      const std::string id = row.value("id", "");
      if (!rows_by_id.emplace(id, std::make_pair(row, s.dir)).second) {
        core::ThrowInputError(s.dir, "job '" + id + "' also appears in " + rows_by_id[id].second);
      }
      if (!fs::is_directory(fs::path(s.dir) / "jobs" / id)) {
        core::ThrowInputError((fs::path(s.dir) / "jobs" / id).string(), "job folder missing");
      }
    }
  }
  json rows = json::array();
  for (const json& id_json : config.at("jobs")) {
    const std::string id = id_json.get<std::string>();
    const auto it = rows_by_id.find(id);
    if (it == rows_by_id.end()) core::ThrowInputError("merge", "job '" + id + "' is in no shard's results");
    rows.push_back(it->second.first);
  }
  if (rows.size() != rows_by_id.size()) core::ThrowInputError("merge", "shards hold jobs that are not in the config");

  // Write: job folders, then the summary files (last, by the unsharded writer).
  std::error_code ec;
  for (const auto& s : shard_dirs) {
    if (fs::weakly_canonical(s, ec) == fs::weakly_canonical(out_dir, ec)) {
      core::ThrowInputError("--out", "must differ from the shard folder " + s);
    }
  }
  fs::create_directories(fs::path(out_dir) / "jobs", ec);
  if (ec) core::ThrowInputError(out_dir, "cannot create the output folder: " + ec.message());
  for (const char* name : {"summary.json", "summary.md", "study.json", "study.csv", "study.html"}) {
    fs::remove(fs::path(out_dir) / name, ec);
  }
  for (const json& row : rows) {
    const std::string id = row.at("id").get<std::string>();
    const fs::path from = fs::path(rows_by_id[id].second) / "jobs" / id;
    const fs::path to = fs::path(out_dir) / "jobs" / id;
    fs::remove_all(to, ec);
    fs::copy(from, to, fs::copy_options::recursive, ec);
    if (ec) core::ThrowInputError(to.string(), "cannot copy the job folder from " + from.string() + ": " + ec.message());
  }
  // A random suite's generated worlds: every shard wrote the same bytes for
  // the scenes it ran.
  if (config.contains("random")) {
    fs::create_directories(fs::path(out_dir) / "scenes", ec);
    for (const ShardInput& s : shards) {
      const fs::path from = fs::path(s.dir) / "scenes";
      if (!fs::is_directory(from)) continue;
      for (const auto& entry : fs::directory_iterator(from)) {
        fs::copy_file(entry.path(), fs::path(out_dir) / "scenes" / entry.path().filename(),
                      fs::copy_options::overwrite_existing, ec);
        if (ec) core::ThrowInputError(entry.path().string(), "cannot copy into " + out_dir + ": " + ec.message());
      }
    }
  }
  MergeResult result;
  result.kind = kind;
  result.shards = static_cast<int>(shards.size());
  result.jobs = static_cast<int>(rows.size());
  if (kind == "suite") {
    fs::remove(fs::path(out_dir) / "summary.html", ec);
    WriteSuiteSummary(out_dir, config, rows, nullptr);
    result.written = {(fs::path(out_dir) / "summary.json").string(), (fs::path(out_dir) / "summary.md").string()};
    if (config.contains("random")) result.written.push_back((fs::path(out_dir) / "summary.html").string());
  } else {
    WriteStudyOutputs(out_dir, config, rows, nullptr);
    result.written = {(fs::path(out_dir) / "study.json").string(), (fs::path(out_dir) / "study.csv").string(),
                      (fs::path(out_dir) / "study.html").string()};
  }
  return result;
}

}  // namespace wheelsight::jobs
