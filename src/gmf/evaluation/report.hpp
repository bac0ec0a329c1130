// SPDX-License-Identifier: MIT
// Reports of an evaluation: a Markdown table a person reads and JSON a script reads. Units follow
// the papers' tables: RR, IP, IR, F1 in %, RE in degrees, TE in cm.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "gmf/evaluation/protocol.hpp"

namespace gmf::evaluation {

struct ReportRow {
    std::string label;  // e.g. "RANSAC-50k / 3DMatch"
    Summary summary;
};

// One Markdown table: | method | pairs | RR | scene RR | RE | TE | IP | IR | F1 | inlier ratio | time |
std::string markdown_table(const std::vector<ReportRow>& rows);

// {"RR", "RE", "TE", "IP", "IR", "F1", "pairs", "scene_RR", "successes", "invalid",
//  "input_inlier_ratio", "mean_correspondences", "mean_time_ms"}
nlohmann::json summary_json(const Summary& s);

// One pair, with its transform, errors and inlier scores, and the ground truth and counts a
// merge of sharded runs recomputes them from (merge.hpp).
nlohmann::json pair_json(const PairResult& r);

// When some pairs hold repeated structure (synthetic benchmarks), two more rows: "LABEL (repeated
// structure)" and "LABEL (other)".
void add_repeated_rows(const std::string& label, const std::vector<PairResult>& pairs,
                       std::vector<ReportRow>* rows);

}  // namespace gmf::evaluation
