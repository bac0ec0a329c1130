// SPDX-License-Identifier: MIT
// The one result type of every estimator (docs/design.md "Exposing an algorithm").
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "gmf/core/pair_views.hpp"

namespace gmf::estimators {

struct RegistrationResult {
    Eigen::Matrix4d T_tgt_src = Eigen::Matrix4d::Identity();  // maps source points into the target
    // One 0/1 flag per input correspondence (||T p - q|| < the estimator's inlier threshold); empty
    // for estimators that work on clouds rather than correspondences (ICP).
    std::vector<std::uint8_t> inlier_mask;
    std::size_t num_inliers = 0;
    int iterations = 0;  // hypotheses drawn (RANSAC), optimiser steps (FGR); 0 when not reported
    bool valid = false;
    std::string reason;  // why valid is false; empty otherwise
    // Which hypothesis a final selection chose (estimators/safeguard.hpp): "learned" or "ransac",
    // "none" when neither was valid. Empty where no selection ran (the classical estimators, a
    // learned method in its pure form).
    std::string selected;
    // A learned method's inlier probability of each input correspondence (the sigmoid of its
    // logit); empty for the classical estimators, whose answer is the 0/1 inlier_mask alone.
    std::vector<double> inlier_probability;
};

}  // namespace gmf::estimators

namespace gmf {
struct Correspondences;
}  // namespace gmf

namespace gmf::estimators {

// An estimator bound to its settings (a learned backbone with its weights, say), called once per
// correspondence set; the pipeline runs it in place of a classical method. Estimators that fuse
// images (GMF) set needs_images, so that the pipeline reads each pair's views for them and a pair
// without views is an error naming it rather than a silent geometry-only answer.
struct CorrespondenceEstimator {
    using Function = std::function<RegistrationResult(const Correspondences&, const PairViews&)>;
    Function function;
    bool needs_images = false;

    explicit operator bool() const { return static_cast<bool>(function); }
    RegistrationResult operator()(const Correspondences& c, const PairViews& views = {}) const {
        return function(c, views);
    }
};

}  // namespace gmf::estimators
