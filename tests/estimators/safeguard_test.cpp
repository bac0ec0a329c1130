// SPDX-License-Identifier: MIT
// The final selection of a learned method: a wrong learned transform loses to guided RANSAC, a
// right one is kept (also where RANSAC alone would fail), degenerate selections are invalid with
// the reason, and the result is deterministic.
#include "gmf/estimators/safeguard.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <iostream>

#include "estimators/test_scene.hpp"
#include "gmf/core/error.hpp"
#include "gmf/core/transform.hpp"
#include "gmf/correspondence/labels.hpp"
#include "gmf/estimators/svd.hpp"
#include "gmf/io/correspondence_file.hpp"
#include "test_data.hpp"

namespace gmf::estimators {
namespace {

constexpr const char* kMac = "3dmatch_fragments_redkitchen/mac_fpfh_correspondences_24_59";

// What a learned solver hands over: T, its inlier mask at τ, valid.
RegistrationResult learned_answer(const Correspondences& c, const Eigen::Matrix4d& T) {
    RegistrationResult r;
    r.T_tgt_src = T;
    r.inlier_mask = correspondence::inlier_labels(c, T, 0.10);
    r.num_inliers = std::size_t(std::count(r.inlier_mask.begin(), r.inlier_mask.end(), 1));
    r.valid = true;
    return r;
}

// An untrained classifier: seeded uniform probabilities.
std::vector<double> random_probabilities(std::size_t n, std::uint64_t seed) {
    Rng rng(seed);
    std::vector<double> p(n);
    for (auto& v : p) v = rng.uniform();
    return p;
}

// The selection between the learned answer and the two RANSACs only: the tests of RANSAC's part.
SafeguardOptions ransac_only() {
    SafeguardOptions o;
    o.sc2pcr = false;
    return o;
}

// A wrong learned answer: 40° and 50 cm away from the truth when composed with it.
Eigen::Matrix4d forty_degrees_off() {
    return make_transform(
        Eigen::AngleAxisd(40.0 * M_PI / 180.0, Eigen::Vector3d(0.3, 0.9, 0.3).normalized())
            .toRotationMatrix(),
        Eigen::Vector3d(0.3, -0.4, 0.0));
}

bool registered(const Eigen::Matrix4d& T, const Eigen::Matrix4d& T_gt) {
    return test::rotation_error_deg(T, T_gt) < 15.0 && test::translation_error_m(T, T_gt) < 0.30;
}

// Real FPFH correspondences (redkitchen 24-59, 5,678, 3.7% inliers) and two wrong learned
// answers: what an untrained weighted solver gives (near-uniform weights, so a least-squares fit
// over everything) and a transform 40° and 50 cm off. RANSAC's hypothesis wins both.
TEST(Safeguard, PicksRansacWhenTheLearnedTransformIsWrong) {
    const auto dir = test::real_data(kMac);
    GMF_REQUIRE_DATA(dir);
    const auto [c, T_gt] = test::read_correspondence_set(dir);
    const Eigen::Matrix4d off = forty_degrees_off();
    SafeguardOptions o = ransac_only();
    o.ransac.seed = 0;
    const RegistrationResult uniform_fit = svd_all(c);
    ASSERT_TRUE(uniform_fit.valid);
    const RegistrationResult untrained = learned_answer(c, uniform_fit.T_tgt_src);
    ASSERT_FALSE(registered(untrained.T_tgt_src, T_gt));
    const SafeguardResult s = safeguard(c, untrained, random_probabilities(c.size(), 1), o);
    ASSERT_TRUE(s.registration.valid) << s.registration.reason;
    EXPECT_EQ(s.registration.selected, "ransac");
    EXPECT_TRUE(registered(s.registration.T_tgt_src, T_gt));
    EXPECT_GT(s.ransac_inliers, 150u);  // 210 true inliers
    EXPECT_LT(s.learned_inliers, s.ransac_inliers / 2);
    EXPECT_EQ(s.registration.num_inliers, s.ransac_inliers);
    std::cout << "[ safeguard ] least-squares T: " << s.learned_inliers << " inliers"
              << (s.learned_rejection.empty() ? "" : " (" + s.learned_rejection + ")")
              << ", guided RANSAC: " << s.ransac_inliers << "\n";

    // 40° off: no inlier at all, so it is out of the competition with the reason.
    const SafeguardResult far =
        safeguard(c, learned_answer(c, off * T_gt), random_probabilities(c.size(), 1), o);
    ASSERT_TRUE(far.registration.valid);
    EXPECT_EQ(far.registration.selected, "ransac");
    EXPECT_TRUE(registered(far.registration.T_tgt_src, T_gt));
    EXPECT_EQ(far.learned_inliers, 0u);
    EXPECT_NE(far.learned_rejection.find("inliers at"), std::string::npos)
        << far.learned_rejection;
}

// A right learned transform (the ground truth, 2° and 3 cm off) is kept: its refit reaches the
// true inliers, and RANSAC, here held to 200 samples at 3.7% inliers, finds nothing better. The
// refit moves it onto the ground truth's inliers.
TEST(Safeguard, KeepsTheLearnedTransformWhenItIsRight) {
    const auto dir = test::real_data(kMac);
    GMF_REQUIRE_DATA(dir);
    const auto [c, T_gt] = test::read_correspondence_set(dir);
    const Eigen::Matrix4d nudge = make_transform(
        Eigen::AngleAxisd(2.0 * M_PI / 180.0, Eigen::Vector3d::UnitZ()).toRotationMatrix(),
        Eigen::Vector3d(0.03, 0.0, 0.0));
    const RegistrationResult right = learned_answer(c, nudge * T_gt);
    SafeguardOptions o = ransac_only();
    o.ransac.seed = 0;
    o.ransac.max_iterations = 200;
    const RegistrationResult ransac_alone = ransac(c, o.ransac);
    EXPECT_FALSE(ransac_alone.valid && registered(ransac_alone.T_tgt_src, T_gt));
    const SafeguardResult s = safeguard(c, right, random_probabilities(c.size(), 2), o);
    ASSERT_TRUE(s.registration.valid) << s.registration.reason;
    EXPECT_EQ(s.registration.selected, "learned");
    EXPECT_TRUE(registered(s.registration.T_tgt_src, T_gt));
    EXPECT_LT(test::rotation_error_deg(s.registration.T_tgt_src, T_gt), 2.0);
    EXPECT_GT(s.learned_inliers, s.ransac_inliers);
    EXPECT_EQ(s.registration.iterations, 400);  // plain and guided RANSAC, 200 each

    // At the full budget both find the pair; a tie or a learned lead keeps the learned answer,
    // and whichever wins registers it.
    SafeguardOptions full = ransac_only();
    const SafeguardResult f = safeguard(c, right, random_probabilities(c.size(), 2), full);
    ASSERT_TRUE(f.registration.valid);
    EXPECT_TRUE(registered(f.registration.T_tgt_src, T_gt));
    EXPECT_EQ(f.registration.selected,
              f.learned_inliers >= f.ransac_inliers ? "learned" : "ransac");
}

// Synthetic: noise-free inliers, outliers at least 1 m off (so no T near the true one picks up
// a stray one), the learned T exact, good probabilities. Both candidates reach the same 300
// inliers; the tie keeps the learned answer. (With outliers near the surface, a T a hair off
// the truth can collect a few more of them: counts then differ by a handful, either way.)
TEST(Safeguard, TieKeepsTheLearnedAnswer) {
    Rng rng(3);
    const Eigen::Matrix4d T = test::random_rigid(rng, M_PI, 2.0);
    Correspondences c = test::make_correspondences(4, 1000, 1000, T);
    for (std::size_t i = 300; i < c.size(); ++i) {
        c.tgt[i] += rng.uniform(1.0, 3.0) * test::random_unit(rng);
    }
    std::vector<double> p(c.size(), 0.1);
    std::fill(p.begin(), p.begin() + 300, 0.9);
    const SafeguardResult s = safeguard(c, learned_answer(c, T), p, ransac_only());
    ASSERT_TRUE(s.registration.valid);
    EXPECT_EQ(s.registration.selected, "learned");
    EXPECT_EQ(s.learned_inliers, s.ransac_inliers);
    EXPECT_EQ(s.learned_inliers, 300u);
    // Confident, right probabilities: guided RANSAC stops after its first block, and so does
    // plain RANSAC at 30% inliers (~250 samples needed).
    EXPECT_EQ(s.registration.iterations, 1024);
    EXPECT_EQ(s.guided_inliers, 300u);
    EXPECT_EQ(s.uniform_inliers, 300u);
}

// A model confidently wrong about a consistent false cluster (repeated structure): 60
// correspondences agree on another motion and get p = 0.95, the 200 true inliers p = 0.05. The
// guided run finds the cluster at once and its adaptive stop, trusting the weights, ends it
// there; plain RANSAC (10% inliers, ~6900 samples) finds the true motion, which has more support.
TEST(Safeguard, PlainRansacCoversConfidentlyWrongProbabilities) {
    Rng rng(21);
    const Eigen::Matrix4d T = test::random_rigid(rng, M_PI, 2.0);
    const Eigen::Matrix4d T_false = test::random_rigid(rng, M_PI, 2.0);
    Correspondences c = test::make_correspondences(22, 2000, 200, T, 0.01);
    std::vector<double> p(c.size(), 0.05);
    for (std::size_t i = 200; i < 260; ++i) {
        c.tgt[i] = apply(T_false, c.src[i]);
        p[i] = 0.95;
    }
    const RegistrationResult fooled = learned_answer(c, T_false);
    SafeguardOptions o = ransac_only();
    o.ransac.seed = 3;
    const RegistrationResult guided_alone = guided_ransac(c, p, o.ransac);
    ASSERT_TRUE(guided_alone.valid);
    EXPECT_FALSE(registered(guided_alone.T_tgt_src, T)) << "the guided run found the truth";
    EXPECT_LE(guided_alone.iterations, 1024);
    const SafeguardResult s = safeguard(c, fooled, p, o);
    ASSERT_TRUE(s.registration.valid);
    EXPECT_EQ(s.registration.selected, "ransac");
    EXPECT_TRUE(registered(s.registration.T_tgt_src, T));
    EXPECT_GE(s.uniform_inliers, 200u);
    EXPECT_EQ(s.ransac_inliers, std::max(s.uniform_inliers, s.guided_inliers));
    EXPECT_GE(s.learned_inliers, 60u);
    EXPECT_LT(s.learned_inliers, s.ransac_inliers);
}

TEST(Safeguard, InvalidLearnedAnswerGoesToRansac) {
    const auto [T, c] = test::rigid_problem(5, 800, 200, 0.01);
    RegistrationResult none;
    none.inlier_mask.assign(c.size(), 0);
    none.reason = "2 correspondences with w > 0; need 3";
    const SafeguardResult s = safeguard(c, none, random_probabilities(c.size(), 7), ransac_only());
    ASSERT_TRUE(s.registration.valid);
    EXPECT_EQ(s.registration.selected, "ransac");
    EXPECT_NE(s.learned_rejection.find("need 3"), std::string::npos) << s.learned_rejection;
    EXPECT_LT(test::rotation_error_deg(s.registration.T_tgt_src, T), 1.0);
    // A non-finite learned T is no candidate either.
    RegistrationResult nan = learned_answer(c, T);
    nan.T_tgt_src(0, 3) = std::nan("");
    EXPECT_EQ(safeguard(c, nan, random_probabilities(c.size(), 7), ransac_only()).registration.selected,
              "ransac");
}

// SC²-PCR among the candidates (the default): with RANSAC starved to 200 samples at 3.7%
// inliers and the learned answer 40° off, SC²-PCR's hypothesis wins and registers the real pair.
TEST(Safeguard, SC2PCRCandidateRegistersWhereStarvedRansacCannot) {
    const auto dir = test::real_data(kMac);
    GMF_REQUIRE_DATA(dir);
    const auto [c, T_gt] = test::read_correspondence_set(dir);
    const Eigen::Matrix4d off = forty_degrees_off();
    SafeguardOptions o;
    o.ransac.seed = 0;
    o.ransac.max_iterations = 200;
    const SafeguardResult s =
        safeguard(c, learned_answer(c, off * T_gt), random_probabilities(c.size(), 4), o);
    ASSERT_TRUE(s.registration.valid) << s.registration.reason;
    EXPECT_EQ(s.registration.selected, "sc2pcr");
    EXPECT_TRUE(registered(s.registration.T_tgt_src, T_gt));
    EXPECT_GT(s.sc2pcr_inliers, 180u);  // 210 true inliers
    EXPECT_GT(s.sc2pcr_inliers, s.ransac_inliers);
    EXPECT_EQ(s.registration.num_inliers, s.sc2pcr_inliers);
}

// Issue 21 item 3: 1000 copies of one row, and collinear rows. A learned solver answers them
// with some T and "valid"; the safeguard says why there is no transform.
TEST(Safeguard, DegenerateSetsAreInvalidWithTheReason) {
    Correspondences copies;
    copies.src.assign(1000, Eigen::Vector3d(0.4, -1.2, 2.5));
    copies.tgt.assign(1000, Eigen::Vector3d(1.0, 0.3, 2.0));
    // Any rotation with the translation that maps the point: an "arbitrary rotation".
    const Eigen::Matrix3d R =
        Eigen::AngleAxisd(1.1, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
    const Eigen::Matrix4d T = make_transform(R, copies.tgt[0] - R * copies.src[0]);
    const RegistrationResult arbitrary = learned_answer(copies, T);
    ASSERT_EQ(arbitrary.num_inliers, 1000u);
    const std::vector<double> high(1000, 0.9);
    EXPECT_NE(learned_selection_degeneracy(copies, arbitrary.inlier_mask, high).find("coincide"),
              std::string::npos);
    const SafeguardResult s = safeguard(copies, arbitrary, high);
    EXPECT_FALSE(s.registration.valid);
    EXPECT_EQ(s.registration.selected, "none");
    EXPECT_NE(s.registration.reason.find("points coincide"), std::string::npos)
        << s.registration.reason;
    EXPECT_NE(s.registration.reason.find("undetermined"), std::string::npos);
    EXPECT_EQ(s.registration.inlier_mask, std::vector<std::uint8_t>(1000, 0));

    // Collinear rows, the learned identity (pointcn's answer when its weights pick them).
    Correspondences line;
    for (int i = 0; i < 50; ++i) {
        line.src.push_back({0.1 * i, 0.0, 1.0});
        line.tgt.push_back({0.1 * i, 0.0, 1.02});
    }
    const RegistrationResult identity = learned_answer(line, Eigen::Matrix4d::Identity());
    const SafeguardResult l = safeguard(line, identity, std::vector<double>(50, 0.7));
    EXPECT_FALSE(l.registration.valid);
    EXPECT_NE(l.learned_rejection.find("collinear"), std::string::npos) << l.learned_rejection;
    EXPECT_NE(l.registration.reason.find("collinear"), std::string::npos);

    // The mask alone suffices: the classifier's rows are not needed to see it.
    EXPECT_FALSE(learned_selection_degeneracy(line, identity.inlier_mask, {}).empty());
    // A set that fixes a rotation is no degeneracy, and neither are fewer than 3 rows.
    Rng rng(9);
    const Correspondences good =
        test::make_correspondences(10, 100, 100, test::random_rigid(rng, 1.0, 1.0));
    EXPECT_EQ(learned_selection_degeneracy(good, std::vector<std::uint8_t>(100, 1), {}), "");
    EXPECT_EQ(learned_selection_degeneracy(line, std::vector<std::uint8_t>(50, 0),
                                           std::vector<double>(50, 0.2)),
              "");
}

TEST(Safeguard, DeterministicAndChecksItsInput) {
    Rng rng(11);
    const Eigen::Matrix4d T = test::random_rigid(rng, M_PI, 2.0);
    const Correspondences c = test::make_correspondences(12, 1200, 60, T, 0.02);
    const RegistrationResult wrong = learned_answer(c, test::random_rigid(rng, M_PI, 2.0));
    const std::vector<double> p = random_probabilities(c.size(), 13);
    const auto [a, b] =
        test::with_one_then_many_threads([&c = c, &wrong, &p] { return safeguard(c, wrong, p); });
    ASSERT_TRUE(a.registration.valid);
    EXPECT_EQ(a.registration.T_tgt_src, b.registration.T_tgt_src);
    EXPECT_EQ(a.registration.selected, b.registration.selected);
    EXPECT_EQ(a.registration.iterations, b.registration.iterations);

    const auto message = [&](const std::vector<double>& probabilities, SafeguardOptions o = {}) {
        try {
            safeguard(c, wrong, probabilities, o);
        } catch (const InvalidArgument& e) {
            return std::string(e.what());
        }
        return std::string("no error");
    };
    EXPECT_NE(message({0.5, 0.5}).find("2 inlier probabilities for 1200"), std::string::npos);
    std::vector<double> bad = p;
    bad[3] = 1.5;
    EXPECT_NE(message(bad).find("inlier probability 3"), std::string::npos);
    SafeguardOptions o;
    o.ransac.max_iterations = 0;
    EXPECT_NE(message(p, o).find("SafeguardOptions.ransac: RANSACOptions.max_iterations"),
              std::string::npos)
        << message(p, o);
}

}  // namespace
}  // namespace gmf::estimators
