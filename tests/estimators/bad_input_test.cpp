// SPDX-License-Identifier: MIT
// Every correspondence estimator on input it cannot solve: too few correspondences, degenerate
// geometry, non-finite coordinates. Expected failures come back as valid = false with a reason,
// the identity and no inliers; malformed input throws InvalidArgument naming the problem. Never a
// transform that looks like an answer.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>
#include <string>

#include "estimators/test_scene.hpp"
#include "gmf/core/error.hpp"
#include "gmf/estimators/fgr.hpp"
#include "gmf/estimators/ransac.hpp"
#include "gmf/estimators/sc2pcr.hpp"
#include "gmf/estimators/svd.hpp"

namespace gmf::estimators {
namespace {

struct Estimator {
    const char* name;
    std::function<RegistrationResult(const Correspondences&)> run;
    std::size_t min_size;  // fewest correspondences it accepts
};

std::vector<Estimator> estimators() {
    return {{"ransac", [](const Correspondences& c) { return ransac(c); }, 3},
            {"svd_all", [](const Correspondences& c) { return svd_all(c); }, 3},
            {"fgr", [](const Correspondences& c) { return fgr(c); }, 10},
            {"sc2pcr", [](const Correspondences& c) { return sc2pcr(c); }, 3}};
}

// A failure that is reported, not a transform: valid false, a reason naming `expect`, the
// identity, a mask of the input's length without inliers.
void expect_refused(const RegistrationResult& r, const Correspondences& c,
                    const std::string& expect, const std::string& context) {
    EXPECT_FALSE(r.valid) << context;
    EXPECT_NE(r.reason.find(expect), std::string::npos)
        << context << ": reason \"" << r.reason << "\" lacks \"" << expect << "\"";
    EXPECT_TRUE(r.T_tgt_src.isIdentity(0.0)) << context << "\n" << r.T_tgt_src;
    EXPECT_EQ(r.inlier_mask.size(), c.size()) << context;
    EXPECT_EQ(r.num_inliers, 0u) << context;
    for (std::uint8_t m : r.inlier_mask) EXPECT_EQ(m, 0) << context;
}

// n exact correspondences of a non-degenerate scene under a fixed motion.
Correspondences exact(std::size_t n) {
    Rng rng(11);
    const Eigen::Matrix4d T = test::random_rigid(rng, 1.0, 1.0);
    return test::make_correspondences(12, n, n, T);
}

TEST(EstimatorBadInput, TooFewCorrespondences) {
    for (const auto& e : estimators()) {
        for (std::size_t n = 0; n < e.min_size; ++n) {
            const Correspondences c = exact(n);
            const std::string context = std::string(e.name) + " with " + std::to_string(n);
            expect_refused(e.run(c), c, "need at least", context);
        }
        // One more and the same clean data is solved: the limit is the estimator's, not the data's.
        const Correspondences enough = exact(std::max<std::size_t>(e.min_size, 20));
        EXPECT_TRUE(e.run(enough).valid) << e.name;
    }
}

TEST(EstimatorBadInput, CollinearAndCoincidentGeometry) {
    // Points on one line (in the source, in the target, or both) leave the rotation about that
    // line free: any transform returned would be arbitrary.
    Correspondences line, tgt_line, same;
    Rng rng(13);
    for (int i = 0; i < 40; ++i) {
        const double s = 0.1 * i;
        line.src.push_back({s, 2.0 * s, -s});
        line.tgt.push_back({1.0 + s, 0.5, 3.0 * s});
        tgt_line.src.push_back({rng.uniform(), rng.uniform(), rng.uniform()});
        tgt_line.tgt.push_back({0.0, 0.0, s});
        same.src.push_back({1.0, 2.0, 3.0});
        same.tgt.push_back({-1.0, 0.0, 4.0});
    }
    for (const auto& e : estimators()) {
        expect_refused(e.run(line), line, "collinear", std::string(e.name) + " on a line");
        expect_refused(e.run(tgt_line), tgt_line, "target points are collinear",
                       std::string(e.name) + " with a collinear target");
        expect_refused(e.run(same), same, "coincide", std::string(e.name) + " on one point");
    }
}

TEST(EstimatorBadInput, NonFiniteCoordinatesThrowNamingTheCorrespondence) {
    for (const auto& e : estimators()) {
        for (double bad : {std::nan(""), std::numeric_limits<double>::infinity()}) {
            for (bool in_src : {true, false}) {
                Correspondences c = exact(30);
                (in_src ? c.src : c.tgt)[17].y() = bad;
                try {
                    e.run(c);
                    ADD_FAILURE() << e.name << ": no exception for a non-finite coordinate";
                } catch (const InvalidArgument& err) {
                    EXPECT_NE(std::string(err.what()).find("correspondence 17"), std::string::npos)
                        << e.name << ": " << err.what();
                }
            }
        }
        Correspondences uneven = exact(30);
        uneven.tgt.pop_back();
        EXPECT_THROW(e.run(uneven), InvalidArgument) << e.name;
    }
}

}  // namespace
}  // namespace gmf::estimators
