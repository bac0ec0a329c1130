// SPDX-License-Identifier: MIT
// The paper's Table 1 on this machine (`gmf experiment timing`): a real pair of the data (its FPFH
// correspondences, drawn to each N with replacement when it has fewer, and its two views) through
// each GMF component, written as OUT/timing.{md,json,html}. LibTorch only (in gmf::torch).
#pragma once

#include <cstdint>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "gmf/evaluation/html_report.hpp"
#include "gmf/experiments/experiment_options.hpp"
#include "gmf/experiments/gmf_timing.hpp"

namespace gmf::experiments {

struct TimingStudy {
    std::string data;   // what it ran on
    std::string pair;   // the pair, its correspondences, the views, threads and repetitions
    std::string intro;  // above the table
    std::vector<int64_t> sizes;
    experiments::GMFTimingResult timing;
};

// On the first pair with two images of options.data's first benchmark; IoError when there is none.
TimingStudy timing_study(const ExperimentOptions& options);

std::string timing_markdown(const TimingStudy& study);
nlohmann::json timing_json(const TimingStudy& study);
evaluation::HtmlReport timing_html(const TimingStudy& study);
// OUT/timing.md, OUT/timing.json, OUT/timing.html, atomically (OUT is created).
void write_timing(const TimingStudy& study, const std::filesystem::path& out);

}  // namespace gmf::experiments
