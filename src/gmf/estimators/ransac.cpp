// SPDX-License-Identifier: MIT
#include "gmf/estimators/ransac.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "gmf/core/error.hpp"
#include "gmf/core/rng.hpp"
#include "gmf/correspondence/labels.hpp"
#include "gmf/estimators/weighted_sampler.hpp"
#include "gmf/geometry/procrustes.hpp"

namespace gmf::estimators {
namespace {

// Hypotheses are drawn serially from one Rng and scored in parallel in blocks of this many; the
// adaptive stop is checked between blocks. Both depend only on the seed, never on the thread
// count, so neither does the result.
constexpr int kBlock = 512;

// A sample triangle thinner than this (twice its area over its longest edge squared) cannot fix a
// rotation about its long axis.
constexpr double kMinTriangleShape = 1e-6;

// Coordinates in float, centred per side, structure-of-arrays: the inlier count is the hot loop
// (N points per hypothesis) and vectorises 4-wide on SSE2. Centring keeps float round-off at
// micrometres even for geo-referenced clouds with large offsets.
struct Soa {
    std::vector<float> sx, sy, sz, tx, ty, tz;
    Eigen::Vector3d src_centre, tgt_centre;
};

Soa make_soa(const Correspondences& c) {
    Soa s;
    const std::size_t n = c.size();
    s.src_centre.setZero();
    s.tgt_centre.setZero();
    for (std::size_t i = 0; i < n; ++i) {
        s.src_centre += c.src[i];
        s.tgt_centre += c.tgt[i];
    }
    s.src_centre /= double(n);
    s.tgt_centre /= double(n);
    for (auto* v : {&s.sx, &s.sy, &s.sz, &s.tx, &s.ty, &s.tz}) v->resize(n);
    for (std::size_t i = 0; i < n; ++i) {
        const Eigen::Vector3d p = c.src[i] - s.src_centre, q = c.tgt[i] - s.tgt_centre;
        s.sx[i] = float(p.x());
        s.sy[i] = float(p.y());
        s.sz[i] = float(p.z());
        s.tx[i] = float(q.x());
        s.ty[i] = float(q.y());
        s.tz[i] = float(q.z());
    }
    return s;
}

// Inliers of T among all correspondences, in the centred frame: q - cq = R (p - cp) + t', with
// t' = R cp + t - cq.
int count_inliers(const Soa& s, const Eigen::Matrix4d& T, float tau2) {
    const Eigen::Matrix3d R = T.topLeftCorner<3, 3>();
    const Eigen::Vector3d tc = R * s.src_centre + T.topRightCorner<3, 1>() - s.tgt_centre;
    const float r00 = float(R(0, 0)), r01 = float(R(0, 1)), r02 = float(R(0, 2));
    const float r10 = float(R(1, 0)), r11 = float(R(1, 1)), r12 = float(R(1, 2));
    const float r20 = float(R(2, 0)), r21 = float(R(2, 1)), r22 = float(R(2, 2));
    const float t0 = float(tc.x()), t1 = float(tc.y()), t2 = float(tc.z());
    const float *sx = s.sx.data(), *sy = s.sy.data(), *sz = s.sz.data();
    const float *tx = s.tx.data(), *ty = s.ty.data(), *tz = s.tz.data();
    const int n = int(s.sx.size());
    int count = 0;
#pragma omp simd reduction(+ : count)
    for (int i = 0; i < n; ++i) {
        const float dx = r00 * sx[i] + r01 * sy[i] + r02 * sz[i] + t0 - tx[i];
        const float dy = r10 * sx[i] + r11 * sy[i] + r12 * sz[i] + t1 - ty[i];
        const float dz = r20 * sx[i] + r21 * sy[i] + r22 * sz[i] + t2 - tz[i];
        count += (dx * dx + dy * dy + dz * dz < tau2) ? 1 : 0;
    }
    return count;
}

bool edges_agree(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& qa,
                 const Eigen::Vector3d& qb, double ratio2) {
    const double ds = (a - b).squaredNorm(), dt = (qa - qb).squaredNorm();
    return !(ds < dt * ratio2 || dt < ds * ratio2);
}

bool thin_triangle(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
    const Eigen::Vector3d u = b - a, v = c - a;
    const double longest = std::max({u.squaredNorm(), v.squaredNorm(), (c - b).squaredNorm()});
    return u.cross(v).norm() <= kMinTriangleShape * longest;
}

// The hypothesis of one 3-point sample, or false when the sample fails the checks.
bool hypothesis(const Correspondences& c, const std::array<std::uint32_t, 3>& s, double ratio2,
                Eigen::Matrix4d* T) {
    const Eigen::Vector3d &p0 = c.src[s[0]], &p1 = c.src[s[1]], &p2 = c.src[s[2]];
    const Eigen::Vector3d &q0 = c.tgt[s[0]], &q1 = c.tgt[s[1]], &q2 = c.tgt[s[2]];
    // Cheapest rejections first: most samples of a 3DMatch FPFH set contain an outlier.
    if (ratio2 > 0.0 &&
        (!edges_agree(p0, p1, q0, q1, ratio2) || !edges_agree(p1, p2, q1, q2, ratio2) ||
         !edges_agree(p2, p0, q2, q0, ratio2))) {
        return false;
    }
    if (thin_triangle(p0, p1, p2) || thin_triangle(q0, q1, q2)) return false;
    const Eigen::Vector3d ps = (p0 + p1 + p2) / 3.0, qs = (q0 + q1 + q2) / 3.0;
    const Eigen::Matrix3d H = (p0 - ps) * (q0 - qs).transpose() +
                              (p1 - ps) * (q1 - qs).transpose() + (p2 - ps) * (q2 - qs).transpose();
    *T = geometry::detail::rigid_from_cross_covariance(H, ps, qs);
    return true;
}

// Distinct uniform triple: draw from shrinking ranges and skip the indices already taken.
std::array<std::uint32_t, 3> draw_triple(Rng& rng, std::uint64_t n) {
    std::uint64_t a = rng.index(n), b = rng.index(n - 1), c = rng.index(n - 2);
    if (b >= a) ++b;
    const std::uint64_t lo = std::min(a, b), hi = std::max(a, b);
    if (c >= lo) ++c;
    if (c >= hi) ++c;
    return {std::uint32_t(a), std::uint32_t(b), std::uint32_t(c)};
}

// Samples needed so that one with all-inlier chance p has been drawn with `confidence` (Open3D's
// formula); +inf when it cannot be reached.
double required_iterations(double p, double confidence) {
    if (p >= 1.0) return 0.0;
    if (confidence >= 1.0 || p <= 0.0) return std::numeric_limits<double>::infinity();
    return std::log(1.0 - confidence) / std::log(1.0 - p);
}

// Plain RANSAC's chance of an all-inlier sample, w^3 for the inlier ratio w (with replacement,
// as Open3D counts it).
double uniform_all_inlier_chance(std::size_t inliers, std::size_t n) {
    const double w = double(inliers) / double(n);
    return w * w * w;
}

// A lower bound on the chance that a weighted sample (three distinct draws, each in proportion to
// the weights left) is all-inlier, for the inliers of T: with m their share of the weight and
// p1 >= p2 the two largest shares among them, the k-th draw lands in the set with chance at least
// m - (the shares already drawn), so P >= m (m - p1) (m - p1 - p2). Same arithmetic as
// count_inliers (up to the compiler's vectorisation), so the set is the one that was counted.
double weighted_all_inlier_chance(const Soa& s, const Eigen::Matrix4d& T, float tau2,
                                  const std::vector<double>& share) {
    const Eigen::Matrix3d R = T.topLeftCorner<3, 3>();
    const Eigen::Vector3d tc = R * s.src_centre + T.topRightCorner<3, 1>() - s.tgt_centre;
    const Eigen::Matrix3f Rf = R.cast<float>();
    const Eigen::Vector3f tf = tc.cast<float>();
    double m = 0.0, p1 = 0.0, p2 = 0.0;
    for (std::size_t i = 0; i < share.size(); ++i) {
        const float dx = Rf(0, 0) * s.sx[i] + Rf(0, 1) * s.sy[i] + Rf(0, 2) * s.sz[i] + tf.x() -
                         s.tx[i];
        const float dy = Rf(1, 0) * s.sx[i] + Rf(1, 1) * s.sy[i] + Rf(1, 2) * s.sz[i] + tf.y() -
                         s.ty[i];
        const float dz = Rf(2, 0) * s.sx[i] + Rf(2, 1) * s.sy[i] + Rf(2, 2) * s.sz[i] + tf.z() -
                         s.tz[i];
        if (!(dx * dx + dy * dy + dz * dz < tau2)) continue;
        const double p = share[i];
        m += p;
        if (p > p1) {
            p2 = p1;
            p1 = p;
        } else if (p > p2) {
            p2 = p;
        }
    }
    return m * std::max(0.0, m - p1) * std::max(0.0, m - p1 - p2);
}

std::vector<std::uint8_t> labels_of(const Correspondences& c, const Eigen::Matrix4d& T, double tau,
                                    std::size_t* count) {
    std::vector<std::uint8_t> mask = correspondence::inlier_labels(c, T, tau);
    *count = std::size_t(std::count(mask.begin(), mask.end(), std::uint8_t(1)));
    return mask;
}

// The sampling weights checked against the correspondences; throws InvalidArgument naming the
// first bad weight.
void check_weights(const std::vector<double>& w, std::size_t n) {
    if (w.size() != n) {
        throw InvalidArgument("guided_ransac: " + std::to_string(w.size()) +
                              " sampling weights for " + std::to_string(n) +
                              " correspondences; need one each");
    }
    for (std::size_t i = 0; i < n; ++i) {
        if (!std::isfinite(w[i]) || w[i] < 0.0) {
            throw InvalidArgument("guided_ransac: sampling weight " + std::to_string(i) + " = " +
                                  std::to_string(w[i]) + ": must be finite and >= 0");
        }
    }
}

RegistrationResult ransac_impl(const Correspondences& c, const RANSACOptions& options,
                               const std::vector<double>* weights);

}  // namespace

void RANSACOptions::validate() const {
    if (max_iterations < 1) {
        throw InvalidArgument("RANSACOptions.max_iterations = " + std::to_string(max_iterations) +
                              ": must be >= 1");
    }
    if (!(confidence > 0.0 && confidence <= 1.0)) {
        throw InvalidArgument("RANSACOptions.confidence = " + std::to_string(confidence) +
                              ": must be in (0, 1]");
    }
    if (!(inlier_threshold > 0.0) || !std::isfinite(inlier_threshold)) {
        throw InvalidArgument("RANSACOptions.inlier_threshold = " +
                              std::to_string(inlier_threshold) + ": must be finite and > 0");
    }
    if (!(edge_length_ratio >= 0.0 && edge_length_ratio < 1.0)) {
        throw InvalidArgument("RANSACOptions.edge_length_ratio = " +
                              std::to_string(edge_length_ratio) + ": must be in [0, 1)");
    }
    if (refine_iterations < 0) {
        throw InvalidArgument("RANSACOptions.refine_iterations = " +
                              std::to_string(refine_iterations) + ": must be >= 0");
    }
    if (!(uniform_fraction >= 0.0 && uniform_fraction <= 1.0)) {
        throw InvalidArgument("RANSACOptions.uniform_fraction = " +
                              std::to_string(uniform_fraction) + ": must be in [0, 1]");
    }
}

RegistrationResult ransac(const Correspondences& c, const RANSACOptions& options) {
    options.validate();
    validate_correspondences(c, "ransac");
    return ransac_impl(c, options, nullptr);
}

RegistrationResult guided_ransac(const Correspondences& c,
                                 const std::vector<double>& sampling_weights,
                                 const RANSACOptions& options) {
    options.validate();
    validate_correspondences(c, "guided_ransac");
    check_weights(sampling_weights, c.size());
    return ransac_impl(c, options, &sampling_weights);
}

RegistrationResult refine_on_inliers(const Correspondences& c, const Eigen::Matrix4d& T,
                                     double inlier_threshold, int iterations) {
    RegistrationResult result;
    Eigen::Matrix4d best_T = T;
    std::size_t count = 0;
    std::vector<std::uint8_t> mask = labels_of(c, best_T, inlier_threshold, &count);
    for (int r = 0; r < iterations && count >= 3; ++r) {
        std::vector<double> w(mask.begin(), mask.end());
        const geometry::ProcrustesResult fit = geometry::weighted_procrustes(c.src, c.tgt, &w);
        if (!fit.valid) break;
        std::size_t refit_count = 0;
        std::vector<std::uint8_t> refit_mask =
            labels_of(c, fit.T_tgt_src, inlier_threshold, &refit_count);
        // The refit minimises the residuals of the current inliers; it is kept unless it loses
        // support, which can happen when the inlier set straddles the threshold.
        if (refit_count < count) break;
        const bool same = refit_mask == mask;
        best_T = fit.T_tgt_src;
        mask = std::move(refit_mask);
        count = refit_count;
        if (same) break;
    }
    result.T_tgt_src = best_T;
    result.inlier_mask = std::move(mask);
    result.num_inliers = count;
    result.valid = count >= 3;
    return result;
}

namespace {

RegistrationResult ransac_impl(const Correspondences& c, const RANSACOptions& options,
                               const std::vector<double>* weights) {
    const char* name = weights ? "guided_ransac" : "ransac";
    RegistrationResult result;
    const std::size_t n = c.size();
    result.inlier_mask.assign(n, 0);
    if (n < 3) {
        result.reason = std::string(name) + ": " + std::to_string(n) +
                        " correspondences; need at least 3";
        return result;
    }
    if (n > std::size_t(std::numeric_limits<int>::max())) {
        throw InvalidArgument(std::string(name) + ": " + std::to_string(n) +
                              " correspondences: too many");
    }
    std::string degenerate = geometry::point_set_degeneracy(c.src, "source");
    if (degenerate.empty()) degenerate = geometry::point_set_degeneracy(c.tgt, "target");
    if (!degenerate.empty()) {
        result.reason =
            std::string(name) + ": all " + degenerate + " (the rotation is undetermined)";
        return result;
    }

    const Soa soa = make_soa(c);
    const float tau2 = float(options.inlier_threshold * options.inlier_threshold);
    const double ratio2 = options.edge_length_ratio * options.edge_length_ratio;
    Rng rng(options.seed);
    // Guided sampling needs weights that can give a distinct triple; others leave it uniform.
    std::optional<WeightedSampler> sampler;
    std::vector<double> share;  // each weight's share of the total, for the adaptive stop
    if (weights) {
        sampler.emplace(*weights);
        if (sampler->usable()) {
            share.resize(n);
            for (std::size_t i = 0; i < n; ++i) share[i] = (*weights)[i] / sampler->total();
        } else {
            sampler.reset();
        }
    }
    const double f = options.uniform_fraction;
    const auto draw = [&]() {
        if (!sampler) return draw_triple(rng, n);
        // One draw decides uniform or weighted, so the mixture holds sample by sample.
        std::array<std::uint32_t, 3> s;
        if (rng.uniform() < f || !sampler->triple(rng, &s)) s = draw_triple(rng, n);
        return s;
    };
    double best_weighted_chance = 0.0;  // guided: weighted_all_inlier_chance of the best so far

    std::vector<std::array<std::uint32_t, 3>> samples(kBlock);
    std::vector<Eigen::Matrix4d> hypotheses(kBlock);
    std::vector<int> scores(kBlock);
    int best_score = -1, done = 0, limit = options.max_iterations;
    Eigen::Matrix4d best_T = Eigen::Matrix4d::Identity();
    while (done < limit) {
        const int nb = std::min(kBlock, limit - done);
        for (int b = 0; b < nb; ++b) samples[std::size_t(b)] = draw();
#pragma omp parallel for schedule(static)
        for (int b = 0; b < nb; ++b) {
            const auto k = std::size_t(b);
            scores[k] = hypothesis(c, samples[k], ratio2, &hypotheses[k])
                            ? count_inliers(soa, hypotheses[k], tau2)
                            : -1;
        }
        // Serial reduction in draw order: ties go to the earliest sample.
        for (int b = 0; b < nb; ++b) {
            if (scores[std::size_t(b)] > best_score) {
                best_score = scores[std::size_t(b)];
                best_T = hypotheses[std::size_t(b)];
                if (sampler) {
                    best_weighted_chance =
                        weighted_all_inlier_chance(soa, best_T, tau2, share);
                }
            }
        }
        done += nb;
        if (best_score > 0) {
            const double uniform = uniform_all_inlier_chance(std::size_t(best_score), n);
            const double p = sampler ? f * uniform + (1.0 - f) * best_weighted_chance : uniform;
            const double need = required_iterations(p, options.confidence);
            if (need < double(limit)) limit = std::max(done, int(std::ceil(need)));
        }
    }
    result.iterations = done;
    if (best_score < 0) {
        result.reason = std::string(name) + ": no sample of " + std::to_string(done) +
                        " passed the edge-length and shape checks";
        return result;
    }

    RegistrationResult refined =
        refine_on_inliers(c, best_T, options.inlier_threshold, options.refine_iterations);
    refined.iterations = done;
    const std::size_t count = refined.num_inliers;
    result = std::move(refined);
    if (count < 3) {
        result.valid = false;
        result.reason = std::string(name) + ": the best hypothesis has " + std::to_string(count) +
                        " inliers at " + std::to_string(options.inlier_threshold) +
                        " m; need at least 3";
        return result;
    }
    result.valid = true;
    return result;
}

}  // namespace
}  // namespace gmf::estimators
