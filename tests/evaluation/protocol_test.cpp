// SPDX-License-Identifier: MIT
#include "gmf/evaluation/protocol.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include "evaluation/pair_result_maker.hpp"
#include "gmf/core/error.hpp"
#include "gmf/core/transform.hpp"
#include "gmf/evaluation/report.hpp"

using namespace gmf::evaluation;

namespace {
PairResult pair(const std::string& scene, double angle_deg, double dt, bool valid = true) {
    return gmf::test::pair_off_by(scene, angle_deg, dt, valid, Eigen::Vector3d::UnitY());
}
}  // namespace

TEST(Protocol, ThresholdsPerDataset) {
    EXPECT_EQ(Protocol::for_dataset("3DMatch").max_rotation_deg, 15.0);
    EXPECT_EQ(Protocol::for_dataset("3dlomatch").max_translation_m, 0.30);
    const auto k = Protocol::for_dataset("KITTI");
    EXPECT_EQ(k.max_rotation_deg, 5.0);
    EXPECT_EQ(k.max_translation_m, 0.60);
    EXPECT_THROW(Protocol::for_dataset("scannet"), gmf::InvalidArgument);
    // A benchmark folder's dataset: KITTI's own, 3DMatch's for the rest.
    EXPECT_EQ(dataset_for_benchmark("KITTI"), "KITTI");
    for (const char* b : {"3DMatch", "3DLoMatch", "synthetic"}) {
        EXPECT_EQ(dataset_for_benchmark(b), "3DMatch") << b;
    }
}

TEST(Protocol, SuccessNeedsBothThresholdsAndAValidResult) {
    const auto p = Protocol::for_dataset("3DMatch");
    auto a = pair("s", 14.9, 0.29);
    score_pair(a, p);
    EXPECT_TRUE(a.success);
    auto b = pair("s", 15.1, 0.0);
    score_pair(b, p);
    EXPECT_FALSE(b.success);
    auto c = pair("s", 0.0, 0.31);
    score_pair(c, p);
    EXPECT_FALSE(c.success);
    auto d = pair("s", 0.0, 0.0, /*valid=*/false);  // identity by accident must not count
    score_pair(d, p);
    EXPECT_FALSE(d.success);
    // The same pair passes 3DMatch but fails KITTI's 5°.
    auto e = pair("s", 6.0, 0.1);
    score_pair(e, Protocol::for_dataset("KITTI"));
    EXPECT_FALSE(e.success);
}

TEST(Protocol, SummaryAveragesErrorsOverSuccessesAndRecallPerScene) {
    const auto p = Protocol::for_dataset("3DMatch");
    // scene A: 2 of 2 succeed (RE 2° and 4°); scene B: 1 of 4 (RE 6°).
    std::vector<PairResult> rs = {pair("A", 2, 0.1), pair("A", 4, 0.1), pair("B", 6, 0.0),
                                  pair("B", 40, 0), pair("B", 0, 1.0), pair("B", 0, 0, false)};
    for (auto& r : rs) score_pair(r, p);
    const auto s = summarize(rs);
    EXPECT_EQ(s.pairs, 6u);
    EXPECT_EQ(s.successes, 3u);
    EXPECT_EQ(s.invalid, 1u);
    EXPECT_NEAR(s.rr, 0.5, 1e-12);
    EXPECT_NEAR(s.scene_rr, (1.0 + 0.25) / 2, 1e-12);
    EXPECT_NEAR(s.re_deg, 4.0, 1e-9);
    EXPECT_NEAR(s.te_m, (0.1 + 0.1 + 0.0) / 3, 1e-12);
    const auto j = summary_json(s);
    EXPECT_NEAR(j["RR"].get<double>(), 50.0, 1e-9);
    EXPECT_NEAR(j["TE"].get<double>(), 100.0 * 0.2 / 3, 1e-9);  // cm
    const std::string md = markdown_table({{"x", s}});
    EXPECT_NE(md.find("| x | 6 | 50.00 | 62.50 | 4.00 | 6.67 |"), std::string::npos) << md;
}

// The hard AUC is averaged over the pairs that have one, and separately over the outvoted ones;
// a classical row (no AUC at all) writes none of its keys.
TEST(Protocol, HardAUCIsAveragedOverThePairsThatHaveOne) {
    std::vector<PairResult> rs = {pair("A", 2, 0.1), pair("A", 2, 0.1), pair("B", 2, 0.1)};
    rs[0].hard_auc = 0.9;
    rs[1].hard_auc = 0.2;
    rs[1].outvoted = true;
    rs[2].outvoted = true;  // no AUC: counts nowhere
    const auto s = summarize(rs);
    EXPECT_NEAR(s.hard_auc, 0.55, 1e-12);
    EXPECT_NEAR(s.hard_auc_outvoted, 0.2, 1e-12);
    EXPECT_EQ(s.outvoted, 1u);
    const auto j = summary_json(s);
    EXPECT_NEAR(j["hard_AUC"].get<double>(), 0.55, 1e-12);
    EXPECT_EQ(j["outvoted_pairs"], 1);
    const auto pj = pair_json(rs[1]);
    EXPECT_EQ(pj["hard_auc"].get<double>(), 0.2);
    EXPECT_TRUE(pj["outvoted"].get<bool>());
    const auto none = summary_json(summarize({pair("A", 2, 0.1)}));
    EXPECT_FALSE(none.contains("hard_AUC"));
    EXPECT_FALSE(none.contains("hard_AUC_outvoted"));
}

TEST(Protocol, NoSuccessGivesNullErrors) {
    std::vector<PairResult> rs = {pair("A", 40, 0)};
    score_pair(rs[0], Protocol::for_dataset("3DMatch"));
    const auto j = summary_json(summarize(rs));
    EXPECT_TRUE(j["RE"].is_null());
    EXPECT_EQ(j["RR"].get<double>(), 0.0);
}
