// SPDX-License-Identifier: MIT
// The data behind an experiment's plots, computed from its PairResults: registration recall as a
// function of one success threshold with the other held at the protocol's value (the
// RR-vs-threshold curves of the papers), the distribution of input inlier ratios, and the W-vs-Wo
// differences of the Summary fields per method. Units are the reports' (report.hpp): %, degrees,
// cm, ms.
#pragma once

#include <limits>
#include <string>
#include <vector>

#include "gmf/evaluation/plots.hpp"
#include "gmf/evaluation/protocol.hpp"

namespace gmf::evaluation {

struct RecallCurveOptions {
    double lo = 0.0;  // first threshold [deg or m]
    // Last threshold; NaN = 15° for rotation, 2 x the protocol's translation threshold for
    // translation (60 cm on 3DMatch, 1.2 m on KITTI).
    double hi = std::numeric_limits<double>::quiet_NaN();
    int steps = 31;  // evenly spaced thresholds from lo to hi, both included
    // Also put the protocol's own threshold on the grid (when inside [lo, hi]), so that the curve
    // passes exactly through summarize()'s RR there.
    bool include_protocol_threshold = true;
    void validate() const;
};

struct RecallCurve {
    std::vector<double> thresholds;  // ascending: RE [deg] or TE [m]
    std::vector<double> recall;      // in [0, 1], one per threshold, non-decreasing
    double fixed_threshold = 0.0;    // the other threshold (protocol's) [m or deg]
    std::size_t pairs = 0;
};

// A pair counts at threshold θ when it is valid, RE < θ and TE < the protocol's TE threshold (the
// strict inequalities of score_pair). An empty result list gives recall 0 everywhere.
RecallCurve recall_vs_rotation(const std::vector<PairResult>& results, const Protocol& protocol,
                               const RecallCurveOptions& options = {});
RecallCurve recall_vs_translation(const std::vector<PairResult>& results, const Protocol& protocol,
                                  const RecallCurveOptions& options = {});

// The curve as a chart series: x = threshold * x_scale (e.g. 100 for cm), y = recall in %.
Series recall_series(const RecallCurve& curve, const std::string& name, double x_scale = 1.0);

// Histogram of the pairs' input_inlier_ratio in %, `bins` bins over [0, hi] with hi the smallest
// of 1, 2, 5, 10, 20, 30, 40, 50, 60, 80 and 100 % that holds the largest ratio.
Histogram inlier_ratio_histogram(const std::vector<PairResult>& results, int bins = 20);

// Summary fields by report name, in report units: "RR", "scene RR", "IP", "IR", "F1",
// "inlier ratio" [%], "RE" [deg], "TE" [cm], "time" [ms], "correspondences", "invalid".
// RE and TE are NaN when no pair succeeded (undefined, report.hpp prints "-").
// InvalidArgument naming the field and the known ones when `field` is unknown.
double summary_field(const Summary& s, const std::string& field);
const std::vector<std::string>& summary_field_names();

// +1 when a higher value of the field is better (RR, IP, IR, F1), -1 when lower is (RE, TE, time,
// invalid), 0 for neither (inlier ratio, correspondences). InvalidArgument for an unknown field.
int summary_field_better(const std::string& field);

// One method evaluated with (W) and without (Wo) the image branch.
struct MethodComparison {
    std::string method;  // e.g. "PointDSC"
    Summary with_images;
    Summary without_images;
};

struct SummaryDelta {
    std::string method;
    std::vector<std::string> fields;
    std::vector<double> with_images, without_images;
    std::vector<double> delta;  // with - without; NaN where either side is NaN
};

std::vector<SummaryDelta> summary_deltas(const std::vector<MethodComparison>& comparisons,
                                         const std::vector<std::string>& fields = {"RR", "IP", "IR",
                                                                                   "F1"});

// Groups = fields, labelled with the direction that is better ("ΔRR ↑ better", "ΔRE ↓ better"),
// series = methods, values = deltas. InvalidArgument when the
// deltas do not all have the same fields.
BarChart delta_chart(const std::vector<SummaryDelta>& deltas);

}  // namespace gmf::evaluation
