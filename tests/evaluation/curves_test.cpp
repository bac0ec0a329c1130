// SPDX-License-Identifier: MIT
#include "gmf/evaluation/curves.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>

#include "evaluation/pair_result_maker.hpp"
#include "gmf/core/error.hpp"
#include "gmf/core/transform.hpp"

using namespace gmf::evaluation;

namespace {

PairResult pair(const std::string& scene, double angle_deg, double dt, bool valid = true) {
    return gmf::test::pair_off_by(scene, angle_deg, dt, valid,
                                  Eigen::Vector3d(1, 2, 3).normalized());
}

// 12 pairs in two scenes, scored by `p`: errors spread over both thresholds, with the edge cases
// (an invalid pair with zero error, a pair with RE but TE too large, RE just above 15°).
std::vector<PairResult> results(const Protocol& p) {
    std::vector<PairResult> rs = {
        pair("A", 0.7, 0.02), pair("A", 2.3, 0.11), pair("A", 4.1, 0.05),   pair("A", 6.6, 0.27),
        pair("A", 9.2, 0.41), pair("A", 14.6, 0.0), pair("B", 15.4, 0.01),  pair("B", 1.1, 0.29),
        pair("B", 3.3, 0.55), pair("B", 30, 2.0),   pair("B", 0, 0, false), pair("B", 12.2, 0.18),
    };
    for (auto& r : rs) score_pair(r, p);
    return rs;
}

void expect_monotone(const RecallCurve& c) {
    ASSERT_EQ(c.thresholds.size(), c.recall.size());
    for (std::size_t k = 1; k < c.recall.size(); ++k) {
        EXPECT_GT(c.thresholds[k], c.thresholds[k - 1]);
        EXPECT_GE(c.recall[k], c.recall[k - 1]) << "at " << c.thresholds[k];
    }
}

double at(const RecallCurve& c, double t) {
    for (std::size_t k = 0; k < c.thresholds.size(); ++k) {
        if (c.thresholds[k] == t) return c.recall[k];
    }
    ADD_FAILURE() << "threshold " << t << " not on the grid";
    return NAN;
}

}  // namespace

TEST(Curves, RecallVsRotationIsMonotoneAndHitsSummarizeRRExactly) {
    const Protocol p = Protocol::for_dataset("3DMatch");
    const auto rs = results(p);
    const Summary s = summarize(rs);
    // Successes (RE < 15 and TE < 0.30, valid): 0.7, 2.3, 4.1, 6.6, 14.6, 1.1, 12.2 -> 7 of 12.
    ASSERT_EQ(s.successes, 7u);
    const RecallCurve c = recall_vs_rotation(rs, p);
    expect_monotone(c);
    EXPECT_EQ(c.thresholds.size(), 31u);  // 0, 0.5, ..., 15: 15 is on the grid already
    EXPECT_EQ(c.thresholds.front(), 0.0);
    EXPECT_EQ(c.thresholds.back(), 15.0);
    EXPECT_EQ(c.fixed_threshold, 0.30);
    EXPECT_EQ(c.pairs, 12u);
    EXPECT_EQ(at(c, 15.0), s.rr);  // exactly, not nearly
    EXPECT_EQ(at(c, 0.0), 0.0);
    EXPECT_DOUBLE_EQ(at(c, 1.0), 1.0 / 12);   // 0.7
    EXPECT_DOUBLE_EQ(at(c, 5.0), 4.0 / 12);   // 0.7, 2.3, 4.1, 1.1
    EXPECT_DOUBLE_EQ(at(c, 10.0), 5.0 / 12);  // + 6.6 (9.2 has TE 0.41)

    // Beyond 15°, the 15.4° pair joins; the 30° pair fails TE, the invalid one never counts.
    RecallCurveOptions wide;
    wide.hi = 40;
    wide.steps = 9;  // 0, 5, ..., 40: 15 is on it
    const RecallCurve w = recall_vs_rotation(rs, p, wide);
    expect_monotone(w);
    EXPECT_EQ(at(w, 15.0), s.rr);
    EXPECT_DOUBLE_EQ(w.recall.back(), 8.0 / 12);
}

TEST(Curves, RecallVsTranslationHitsSummarizeRRAtTheProtocolThreshold) {
    const Protocol p = Protocol::for_dataset("3DMatch");
    const auto rs = results(p);
    const Summary s = summarize(rs);
    RecallCurveOptions o;
    o.steps = 7;  // 0, 0.1, ..., 0.6 m; 0.6 * 3 / 6 misses 0.30 by round-off and is snapped to it
    const RecallCurve c = recall_vs_translation(rs, p, o);
    expect_monotone(c);
    EXPECT_EQ(c.thresholds.size(), 7u);
    EXPECT_EQ(c.thresholds.back(), 0.60);  // default hi = 2 x 30 cm
    EXPECT_EQ(c.fixed_threshold, 15.0);
    EXPECT_EQ(at(c, 0.30), s.rr);
    EXPECT_EQ(at(c, 0.0), 0.0);
    // TE < 0.6 with RE < 15: the 7 successes + 9.2°/0.41 + 3.3°/0.55 -> 9.
    EXPECT_DOUBLE_EQ(c.recall.back(), 9.0 / 12);
    const Series ser = recall_series(c, "m", 100.0);  // cm and %
    EXPECT_DOUBLE_EQ(ser.x.back(), 60.0);
    EXPECT_DOUBLE_EQ(ser.y.back(), 75.0);
}

TEST(Curves, TheProtocolThresholdIsInsertedWhenOffTheGrid) {
    const Protocol k = Protocol::for_dataset("KITTI");  // 5°, 0.6 m
    const auto rs = results(k);
    RecallCurveOptions o;
    o.steps = 4;  // 0, 5, 10, 15 holds 5; force it off with hi = 14
    o.hi = 14;
    const RecallCurve c = recall_vs_rotation(rs, k, o);
    expect_monotone(c);
    EXPECT_EQ(c.thresholds.size(), 5u);
    EXPECT_EQ(at(c, 5.0), summarize(rs).rr);
    o.include_protocol_threshold = false;
    EXPECT_EQ(recall_vs_rotation(rs, k, o).thresholds.size(), 4u);
}

TEST(Curves, EdgeCasesAndBadOptions) {
    const Protocol p;
    const RecallCurve e = recall_vs_rotation({}, p);
    for (double r : e.recall) EXPECT_EQ(r, 0.0);
    // A NaN error never passes, whatever the threshold.
    PairResult bad;
    bad.valid = true;
    bad.rotation_error_deg = NAN;
    bad.translation_error_m = 0.0;
    EXPECT_EQ(recall_vs_rotation({bad}, p).recall.back(), 0.0);
    RecallCurveOptions o;
    o.steps = 1;
    EXPECT_THROW(recall_vs_rotation({}, p, o), gmf::InvalidArgument);
    o = {};
    o.lo = 5;
    o.hi = 2;
    EXPECT_THROW(recall_vs_translation({}, p, o), gmf::InvalidArgument);
    o = {};
    o.lo = 20;  // above the default hi of 15°
    EXPECT_THROW(recall_vs_rotation({}, p, o), gmf::InvalidArgument);
}

TEST(Curves, InlierRatioHistogramInPercent) {
    std::vector<PairResult> rs(5);
    rs[0].input_inlier_ratio = 0.02;
    rs[1].input_inlier_ratio = 0.04;
    rs[2].input_inlier_ratio = 0.51;
    rs[3].input_inlier_ratio = 1.0;
    rs[4].input_inlier_ratio = NAN;
    const Histogram h = inlier_ratio_histogram(rs, 20);
    EXPECT_EQ(h.lo, 0.0);
    EXPECT_EQ(h.hi, 100.0);
    EXPECT_EQ(h.counts[0], 2u);
    EXPECT_EQ(h.counts[10], 1u);
    EXPECT_EQ(h.counts[19], 1u);
    EXPECT_EQ(h.non_finite, 1u);
    EXPECT_EQ(h.total(), 4u);
}

// FPFH pairs sit at a few percent: the axis shrinks to the smallest round range holding them all,
// so they spread over the bars instead of filling the first one.
TEST(Curves, InlierRatioHistogramAxisFitsTheData) {
    std::vector<PairResult> rs(4);
    rs[0].input_inlier_ratio = 0.004;
    rs[1].input_inlier_ratio = 0.012;
    rs[2].input_inlier_ratio = 0.031;
    rs[3].input_inlier_ratio = 0.048;
    const Histogram h = inlier_ratio_histogram(rs, 10);
    EXPECT_EQ(h.hi, 5.0);
    EXPECT_EQ(h.counts, (std::vector<std::size_t>{1, 0, 1, 0, 0, 0, 1, 0, 0, 1}));
    rs[3].input_inlier_ratio = 0.05;  // on the edge: still [0, 5], in the closed last bin
    EXPECT_EQ(inlier_ratio_histogram(rs, 10).hi, 5.0);
    rs[3].input_inlier_ratio = 0.0501;
    EXPECT_EQ(inlier_ratio_histogram(rs, 10).hi, 10.0);
    rs.assign(2, PairResult{});  // all zero: the smallest range
    EXPECT_EQ(inlier_ratio_histogram(rs, 10).hi, 1.0);
}

TEST(Curves, WVersusWoDeltasPerMethod) {
    Summary w, wo;
    w.pairs = wo.pairs = 10;
    w.successes = 8;
    w.rr = 0.8;
    w.re_deg = 2.0;
    w.f1 = 0.70;
    wo.successes = 7;
    wo.rr = 0.7;
    wo.re_deg = 2.5;
    wo.f1 = 0.75;
    Summary none;  // no success: RE undefined
    none.pairs = 10;
    const auto d = summary_deltas({{"PointDSC", w, wo}, {"PointCN", none, wo}}, {"RR", "RE", "F1"});
    ASSERT_EQ(d.size(), 2u);
    EXPECT_NEAR(d[0].delta[0], 10.0, 1e-9);  // RR in percentage points
    EXPECT_NEAR(d[0].delta[1], -0.5, 1e-9);
    EXPECT_NEAR(d[0].delta[2], -5.0, 1e-9);
    EXPECT_NEAR(d[0].with_images[0], 80.0, 1e-9);
    EXPECT_TRUE(std::isnan(d[1].delta[1]));  // RE of a method without success has no delta
    EXPECT_NEAR(d[1].delta[0], -70.0, 1e-9);
    const BarChart c = delta_chart(d);
    EXPECT_EQ(c.groups, (std::vector<std::string>{"\xCE\x94RR \xE2\x86\x91 better",
                                                  "\xCE\x94RE \xE2\x86\x93 better",
                                                  "\xCE\x94"
                                                  "F1 \xE2\x86\x91 better"}));
    EXPECT_EQ(summary_field_better("TE"), -1);
    EXPECT_EQ(summary_field_better("IP"), 1);
    EXPECT_EQ(summary_field_better("correspondences"), 0);
    EXPECT_THROW(summary_field_better("recall"), gmf::InvalidArgument);
    EXPECT_EQ(c.series, (std::vector<std::string>{"PointDSC", "PointCN"}));
    EXPECT_EQ(c.values[0], d[0].delta);
    EXPECT_THROW(summary_field(w, "recall"), gmf::InvalidArgument);
    EXPECT_EQ(summary_field_names().size(), 11u);
    for (const auto& f : summary_field_names()) EXPECT_NO_THROW(summary_field(w, f));
}
