// SPDX-License-Identifier: MIT
#include "gmf/evaluation/report.hpp"

#include <cmath>
#include <cstdio>

namespace gmf::evaluation {

namespace {
std::string fmt(const char* f, double v) {
    char buf[64];
    std::snprintf(buf, sizeof buf, f, v);
    return buf;
}

nlohmann::json matrix_json(const Eigen::Matrix4d& T) {
    nlohmann::json rows = nlohmann::json::array();
    for (int r = 0; r < 4; ++r) rows.push_back({T(r, 0), T(r, 1), T(r, 2), T(r, 3)});
    return rows;
}
}  // namespace

std::string markdown_table(const std::vector<ReportRow>& rows) {
    std::string out =
        "| method | pairs | RR (%) | scene RR (%) | RE (°) | TE (cm) | IP (%) | IR (%) | F1 (%) | "
        "inlier ratio (%) | time (ms) |\n"
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n";
    for (const auto& row : rows) {
        const Summary& s = row.summary;
        // RE/TE are undefined without a successful pair: print a dash, not a misleading 0.
        const std::string re = s.successes ? fmt("%.2f", s.re_deg) : "-";
        const std::string te = s.successes ? fmt("%.2f", s.te_m * 100.0) : "-";
        out += "| " + row.label + " | " + std::to_string(s.pairs) + " | " +
               fmt("%.2f", s.rr * 100) + " | " + fmt("%.2f", s.scene_rr * 100) + " | " + re +
               " | " + te + " | " + fmt("%.2f", s.ip * 100) + " | " + fmt("%.2f", s.ir * 100) +
               " | " + fmt("%.2f", s.f1 * 100) + " | " + fmt("%.2f", s.input_inlier_ratio * 100) +
               " | " + fmt("%.1f", s.mean_time_ms) + " |\n";
    }
    return out;
}

nlohmann::json summary_json(const Summary& s) {
    nlohmann::json j;
    j["pairs"] = s.pairs;
    j["successes"] = s.successes;
    j["invalid"] = s.invalid;
    j["RR"] = s.rr * 100.0;
    j["scene_RR"] = s.scene_rr * 100.0;
    // null rather than 0 when no pair succeeded: 0° would read as perfect.
    j["RE"] = s.successes ? nlohmann::json(s.re_deg) : nlohmann::json(nullptr);
    j["TE"] = s.successes ? nlohmann::json(s.te_m * 100.0) : nlohmann::json(nullptr);
    j["IP"] = s.ip * 100.0;
    j["IR"] = s.ir * 100.0;
    j["F1"] = s.f1 * 100.0;
    j["input_inlier_ratio"] = s.input_inlier_ratio * 100.0;
    j["mean_correspondences"] = s.mean_correspondences;
    j["mean_time_ms"] = s.mean_time_ms;
    // Only where a learned method gave inlier probabilities (a classical row has none).
    if (std::isfinite(s.weight_auc)) j["weight_AUC"] = s.weight_auc;
    if (std::isfinite(s.hard_auc)) {
        j["hard_AUC"] = s.hard_auc;
        j["outvoted_pairs"] = s.outvoted;
        if (s.outvoted) j["hard_AUC_outvoted"] = s.hard_auc_outvoted;
    }
    return j;
}

nlohmann::json pair_json(const PairResult& r) {
    nlohmann::json j;
    j["scene"] = r.scene;
    j["i"] = r.i;
    j["j"] = r.j;
    j["valid"] = r.valid;
    if (!r.reason.empty()) j["reason"] = r.reason;
    if (r.error) j["error"] = true;
    j["success"] = r.success;
    j["RE"] = r.rotation_error_deg;
    j["TE"] = r.translation_error_m * 100.0;
    j["IP"] = r.inliers.precision * 100.0;
    j["IR"] = r.inliers.recall * 100.0;
    j["F1"] = r.inliers.f1 * 100.0;
    j["input_inlier_ratio"] = r.input_inlier_ratio * 100.0;
    j["num_correspondences"] = r.num_correspondences;
    j["time_ms"] = r.time_ms;
    if (std::isfinite(r.weight_auc)) j["weight_auc"] = r.weight_auc;
    if (std::isfinite(r.hard_auc)) {
        j["hard_auc"] = r.hard_auc;
        j["outvoted"] = r.outvoted;
    }
    j["repeated"] = r.repeated;
    if (r.overlap >= 0) j["overlap"] = r.overlap;
    j["transform"] = matrix_json(r.T_tgt_src);
    // What a merge of sharded runs needs to recompute every metric bit for bit (merge.hpp).
    j["T_gt"] = matrix_json(r.T_gt);
    j["predicted_inliers"] = r.inliers.predicted;
    j["true_inliers"] = r.inliers.true_inliers;
    j["true_positives"] = r.inliers.true_positives;
    j["input_inliers"] = static_cast<std::size_t>(
        std::llround(r.input_inlier_ratio * double(r.num_correspondences)));
    return j;
}

void add_repeated_rows(const std::string& label, const std::vector<PairResult>& pairs,
                       std::vector<ReportRow>* rows) {
    std::vector<PairResult> rep, other;
    for (const auto& p : pairs) (p.repeated ? rep : other).push_back(p);
    if (rep.empty()) return;
    rows->push_back({label + " (repeated structure)", summarize(rep)});
    rows->push_back({label + " (other)", summarize(other)});
}

}  // namespace gmf::evaluation
