// SPDX-License-Identifier: MIT
#include "gmf/evaluation/merge.hpp"

#include <gtest/gtest.h>

#include "gmf/core/error.hpp"

namespace gmf::evaluation {
namespace {

PairResult sample_pair() {
    PairResult r;
    r.scene = "s";
    r.i = 3;
    r.j = 7;
    r.valid = true;
    r.T_gt.topRightCorner<3, 1>() << 0.1, -0.2, 0.3;
    r.T_tgt_src = r.T_gt;
    r.T_tgt_src(0, 3) += 1.0 / 3.0;  // a value with no short decimal form
    r.num_correspondences = 977;
    r.input_inlier_ratio = 31.0 / 977.0;
    r.inliers = inlier_scores_from_counts(29, 31, 23);
    r.time_ms = 12.5;
    score_pair(r, Protocol::for_dataset("3DMatch"));
    return r;
}

// A record read back gives the metrics the run computed, bit for bit.
TEST(EvaluationMerge, APairRecordReadsBackExactly) {
    const PairResult r = sample_pair();
    const nlohmann::json j = nlohmann::json::parse(pair_json(r).dump());
    const PairResult back = pair_from_json(j, Protocol::for_dataset("3DMatch"), "x.json");
    EXPECT_EQ(back.rotation_error_deg, r.rotation_error_deg);
    EXPECT_EQ(back.translation_error_m, r.translation_error_m);
    EXPECT_EQ(back.success, r.success);
    EXPECT_FALSE(back.success);  // 33 cm off
    EXPECT_EQ(back.inliers.precision, r.inliers.precision);
    EXPECT_EQ(back.inliers.recall, r.inliers.recall);
    EXPECT_EQ(back.inliers.f1, r.inliers.f1);
    EXPECT_EQ(back.input_inlier_ratio, r.input_inlier_ratio);
    EXPECT_EQ(back.T_tgt_src, r.T_tgt_src);
}

TEST(EvaluationMerge, MalformedRecordsAndShardSetsAreRefused) {
    nlohmann::json j = pair_json(sample_pair());
    j.erase("T_gt");
    EXPECT_THROW(pair_from_json(j, Protocol{}, "x.json"), FormatError);
    j = pair_json(sample_pair());
    j["true_positives"] = 40;  // more than predicted
    EXPECT_THROW(pair_from_json(j, Protocol{}, "x.json"), FormatError);
    j = pair_json(sample_pair());
    j["input_inliers"] = 5000;
    EXPECT_THROW(pair_from_json(j, Protocol{}, "x.json"), FormatError);
    const nlohmann::json shard = {{"shard", {{"index", 0}, {"count", 2}}},
                                  {"method", "ransac"},
                                  {"benchmarks", nlohmann::json::object()},
                                  {"per_pair", nlohmann::json::array()}};
    EXPECT_THROW(merge_shards({shard, shard}, {"a.json", "b.json"}), InvalidArgument);
    EXPECT_THROW(merge_shards({shard}, {"a.json"}), InvalidArgument);  // shard 1 missing
    EXPECT_THROW(merge_shards({nlohmann::json::object()}, {"a.json"}), FormatError);
}

}  // namespace
}  // namespace gmf::evaluation
