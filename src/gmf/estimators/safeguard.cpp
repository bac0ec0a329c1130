// SPDX-License-Identifier: MIT
#include "gmf/estimators/safeguard.hpp"

#include <cmath>
#include <string>

#include "gmf/core/error.hpp"
#include "gmf/core/rng.hpp"
#include "gmf/geometry/procrustes.hpp"

namespace gmf::estimators {
namespace {

std::string degeneracy_of_rows(const Correspondences& c, const std::vector<bool>& take,
                               std::size_t count) {
    std::vector<Eigen::Vector3d> src, tgt;
    src.reserve(count);
    tgt.reserve(count);
    for (std::size_t i = 0; i < c.size(); ++i) {
        if (!take[i]) continue;
        src.push_back(c.src[i]);
        tgt.push_back(c.tgt[i]);
    }
    std::string d = geometry::point_set_degeneracy(src, "source");
    if (d.empty()) d = geometry::point_set_degeneracy(tgt, "target");
    return d;
}

void check_probabilities(const std::vector<double>& p, std::size_t n) {
    if (p.size() != n) {
        throw InvalidArgument("safeguard: " + std::to_string(p.size()) +
                              " inlier probabilities for " + std::to_string(n) +
                              " correspondences; need one each");
    }
    for (std::size_t i = 0; i < n; ++i) {
        if (!(p[i] >= 0.0 && p[i] <= 1.0)) {
            throw InvalidArgument("safeguard: inlier probability " + std::to_string(i) + " = " +
                                  std::to_string(p[i]) + ": must be in [0, 1]");
        }
    }
}

}  // namespace

void SafeguardOptions::validate() const {
    try {
        ransac.validate();
    } catch (const InvalidArgument& e) {
        throw InvalidArgument(std::string("SafeguardOptions.ransac: ") + e.what());
    }
    try {
        sc2pcr_options.validate();
    } catch (const InvalidArgument& e) {
        throw InvalidArgument(std::string("SafeguardOptions.sc2pcr_options: ") + e.what());
    }
}

std::string learned_selection_degeneracy(const Correspondences& c,
                                         const std::vector<std::uint8_t>& inlier_mask,
                                         const std::vector<double>& inlier_probabilities) {
    const std::size_t n = c.size();
    std::vector<bool> take(n, false);
    std::size_t count = 0;
    for (std::size_t i = 0; i < n; ++i) {
        // The classifier's accepted rows count too: a weighted solver (pointcn) fits on them even
        // when the transform it returns labels none of them inliers.
        take[i] = (i < inlier_mask.size() && inlier_mask[i] != 0) ||
                  (i < inlier_probabilities.size() && inlier_probabilities[i] > 0.5);
        count += take[i] ? 1 : 0;
    }
    if (count < 3) return "";
    const std::string d = degeneracy_of_rows(c, take, count);
    if (d.empty()) return "";
    return "the " + std::to_string(count) + " correspondences it selected: all " + d +
           " (the rotation is undetermined)";
}

SafeguardResult safeguard(const Correspondences& c, const RegistrationResult& learned,
                          const std::vector<double>& inlier_probabilities,
                          const SafeguardOptions& options) {
    options.validate();
    validate_correspondences(c, "safeguard");
    check_probabilities(inlier_probabilities, c.size());
    const double tau = options.ransac.inlier_threshold;
    SafeguardResult out;

    // The learned candidate: its transform, refit exactly as RANSAC's best sample is, so that the
    // two counts compare like with like (a raw 3-point hypothesis would understate RANSAC against
    // a learned T that is already a fit on many inliers).
    RegistrationResult lr;
    if (!learned.valid) {
        out.learned_rejection =
            "learned: " + (learned.reason.empty() ? std::string("no transform") : learned.reason);
    } else if (!learned.T_tgt_src.allFinite()) {
        out.learned_rejection = "learned: its transform is not finite";
    } else if (const std::string d =
                   learned_selection_degeneracy(c, learned.inlier_mask, inlier_probabilities);
               !d.empty()) {
        out.learned_rejection = "learned: " + d;
    } else {
        lr = refine_on_inliers(c, learned.T_tgt_src, tau, options.ransac.refine_iterations);
        if (!lr.valid) {
            out.learned_rejection = "learned: its transform has " +
                                    std::to_string(lr.num_inliers) + " inliers at " +
                                    std::to_string(tau) + " m; need at least 3";
        } else if (const std::string d2 = learned_selection_degeneracy(c, lr.inlier_mask, {});
                   !d2.empty()) {
            // E.g. 1000 copies of one row: every T through that point has 1000 inliers.
            out.learned_rejection = "learned: after the refit, " + d2;
        } else {
            out.learned_inliers = lr.num_inliers;
        }
    }

    // The RANSAC candidates are RANSAC's answers as they stand (no extra test). Plain RANSAC
    // runs with its full budget and stop: the guided run's adaptive stop trusts the
    // probabilities, and a model confidently wrong about a consistent false cluster (repeated
    // structure, low overlap) stops it early on that cluster; with plain RANSAC among the
    // candidates the selection has at least the support RANSAC alone finds for this seed.
    RegistrationResult plain = ransac(c, options.ransac);
    RANSACOptions guided_options = options.ransac;
    guided_options.seed = Rng(options.ransac.seed).fork(0x67756964ULL).next_u64();  // own stream
    RegistrationResult guided = guided_ransac(c, inlier_probabilities, guided_options);
    out.uniform_inliers = plain.valid ? plain.num_inliers : 0;
    out.guided_inliers = guided.valid ? guided.num_inliers : 0;
    const int iterations = plain.iterations + guided.iterations;
    // Ties go to the guided run, whose samples favour the classifier's inliers.
    RegistrationResult rr =
        guided.valid && (!plain.valid || guided.num_inliers >= plain.num_inliers)
            ? std::move(guided)
            : std::move(plain);
    if (rr.valid) {
        out.ransac_inliers = rr.num_inliers;
        rr.selected = "ransac";
    } else {
        out.ransac_rejection = rr.reason;
    }
    if (options.sc2pcr) {
        // SC²-PCR as it stands (its own refits); it replaces RANSAC's answer on a tie, being the
        // stronger estimator on every benchmark here (docs/sc2pcr.md).
        SC2PCROptions so = options.sc2pcr_options;
        so.inlier_threshold = tau;
        RegistrationResult sc = sc2pcr(c, so, &inlier_probabilities);
        if (sc.valid) {
            out.sc2pcr_inliers = sc.num_inliers;
            if (!rr.valid || sc.num_inliers >= rr.num_inliers) {
                rr = std::move(sc);
                rr.selected = "sc2pcr";
                out.ransac_rejection.clear();
            }
        } else if (!rr.valid) {
            out.ransac_rejection += "; " + sc.reason;
        }
    }

    const bool learned_ok = out.learned_rejection.empty();
    if (learned_ok && (!rr.valid || lr.num_inliers >= rr.num_inliers)) {
        out.registration = std::move(lr);
        out.registration.selected = "learned";
    } else if (rr.valid) {
        out.registration = std::move(rr);  // selected: "ransac" or "sc2pcr"
    } else {
        out.registration.inlier_mask.assign(c.size(), 0);
        out.registration.valid = false;
        out.registration.reason =
            "safeguard: neither candidate is valid (" + out.learned_rejection + "; " +
            out.ransac_rejection + ")";
        out.registration.selected = "none";
    }
    out.registration.iterations = iterations;
    return out;
}

}  // namespace gmf::estimators
