// `wheelsight merge DIR... --out DIR`: combines the folders of a sharded
// suite or study (each written with --shard i/N) into exactly what the
// unsharded run writes: the job folders are copied and summary.json /
// summary.md (suite) or study.json / study.csv / study.html (study) are
// rewritten by the same writer, so they are byte-identical to the
// unsharded run's. Refuses (naming the folder) shards of different
// configurations, a missing or duplicated shard, and jobs missing from
// their shard's folder; nothing is written to --out before every input
// has been checked.
#pragma once

#include <string>
#include <vector>

namespace wheelsight::jobs {

struct MergeResult {
  std::string kind;                 // "suite" or "study"
  int shards = 0;
  int jobs = 0;
  std::vector<std::string> written; // the summary files
};

MergeResult MergeShards(const std::vector<std::string>& shard_dirs, const std::string& out_dir);

}  // namespace wheelsight::jobs
