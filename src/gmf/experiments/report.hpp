// SPDX-License-Identifier: MIT
// What a study of `gmf experiment` hands over, and the three files made from it: NAME.md (the
// paper-shaped table, also printed), NAME.json (every row with its per-pair records) and the
// self-contained NAME.html (evaluation/html_report.hpp): the tables, W − Wo bars that say which
// way is better, recall curves, the input inlier ratio of each benchmark, and one pair drawn
// for a person (its correspondences by ground truth and by each method's weights, each method's
// alignment next to the ground truth, and an interactive 3-D view of them).
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "gmf/evaluation/curves.hpp"
#include "gmf/evaluation/html_report.hpp"
#include "gmf/pipeline/evaluate_dataset.hpp"

namespace gmf::experiments {

// One evaluated configuration of a study. Rows evaluated with EvaluateOptions::detailed_pairs >= 1
// feed the drawn pair.
struct ExperimentRow {
    std::string label;      // e.g. "pointdsc+gmf / 3DMatch"
    std::string method;     // e.g. "pointdsc"
    std::string condition;  // "W", "Wo", a perturbation, or "" for baselines
    std::string benchmark;
    pipeline::EvaluateResult result;
};

struct ExperimentReport {
    std::string name;      // the study: file stem and title
    std::string data;      // what it ran on (--data), recorded in the JSON
    std::string intro;     // what the study is, above the table
    std::string settings;  // what changes every row and is not a default; "" = nothing
    nlohmann::json settings_json = nlohmann::json::object();
    std::vector<ExperimentRow> rows;
    std::vector<evaluation::MethodComparison> comparisons;  // W vs Wo; empty = no Δ section
};

struct ReportOptions {
    std::size_t max_lines = 150;  // correspondence lines drawn per picture (balanced by class)
    int thumbnail_width = 420;    // [px] of each method's picture
    evaluation::PointViewerOptions viewer;
    void validate() const;
};

// The Markdown of NAME.md: title, intro and settings, the summary table, the W − Wo table.
std::string report_markdown(const ExperimentReport& report);

// NAME.json: the study, its settings and every row's summary with its per-pair records.
nlohmann::json report_json(const ExperimentReport& report);

// The HTML report. The drawn pair is the first detailed pair of the first benchmark's rows: its
// clouds, reference images and camera-intrinsics.txt are read from the dataset; a pair without
// images or intrinsics is drawn in 3-D only. IoError/FormatError naming a file that cannot be read.
evaluation::HtmlReport report_html(const ExperimentReport& report, const ReportOptions& options = {});

// Writes OUT/NAME.md, OUT/NAME.json and OUT/NAME.html (atomically; OUT is created).
void write_report(const ExperimentReport& report, const std::filesystem::path& out,
                  const ReportOptions& options = {});

}  // namespace gmf::experiments
