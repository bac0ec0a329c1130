// SPDX-License-Identifier: MIT
// The shards of one evaluation (`gmf evaluate --shard I/N`, each writing the JSON of
// `gmf evaluate --json`) merged into the report the unsharded run gives: the same per-pair
// records in the same order, and every metric recomputed from them by the same code, so RR, RE,
// TE, IP, IR, F1 and the inlier ratio are equal bit for bit. Times are the shards' own (their
// sums and means), since they were measured on whichever machine ran each shard.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "gmf/evaluation/report.hpp"

namespace gmf::evaluation {

struct MergedEvaluation {
    nlohmann::json json;          // what `gmf evaluate --json` writes, plus "merged_shards"
    std::vector<ReportRow> rows;  // the Markdown table's rows, as `gmf evaluate` prints them
};

// `shards[k]` is the parsed file `names[k]`. Throws FormatError naming the file when a shard is
// not an evaluation JSON or a record is malformed, and InvalidArgument when the files are not
// the N shards of one run (different method, dataset or options; an index missing or twice).
MergedEvaluation merge_shards(const std::vector<nlohmann::json>& shards,
                              const std::vector<std::string>& names);

// A per-pair record of pair_json back into a PairResult, its errors and success recomputed
// under `protocol` (score_pair). FormatError naming `name` when a field is missing or mistyped.
PairResult pair_from_json(const nlohmann::json& j, const Protocol& protocol,
                          const std::string& name);

}  // namespace gmf::evaluation
