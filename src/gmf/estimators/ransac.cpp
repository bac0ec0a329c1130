// SPDX-License-Identifier: MIT
#include "gmf/estimators/ransac.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "gmf/core/error.hpp"
#include "gmf/core/rng.hpp"
#include "gmf/correspondence/labels.hpp"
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

// Samples needed so that an all-inlier one has been drawn with `confidence` (Open3D's formula);
// +inf when it cannot be reached.
double required_iterations(std::size_t inliers, std::size_t n, double confidence) {
    const double w = double(inliers) / double(n);
    const double p = w * w * w;
    if (p >= 1.0) return 0.0;
    if (confidence >= 1.0 || p <= 0.0) return std::numeric_limits<double>::infinity();
    return std::log(1.0 - confidence) / std::log(1.0 - p);
}

std::vector<std::uint8_t> labels_of(const Correspondences& c, const Eigen::Matrix4d& T, double tau,
                                    std::size_t* count) {
    std::vector<std::uint8_t> mask = correspondence::inlier_labels(c, T, tau);
    *count = std::size_t(std::count(mask.begin(), mask.end(), std::uint8_t(1)));
    return mask;
}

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
}

RegistrationResult ransac(const Correspondences& c, const RANSACOptions& options) {
    options.validate();
    validate_correspondences(c, "ransac");
    RegistrationResult result;
    const std::size_t n = c.size();
    result.inlier_mask.assign(n, 0);
    if (n < 3) {
        result.reason = "ransac: " + std::to_string(n) + " correspondences; need at least 3";
        return result;
    }
    if (n > std::size_t(std::numeric_limits<int>::max())) {
        throw InvalidArgument("ransac: " + std::to_string(n) + " correspondences: too many");
    }
    std::string degenerate = geometry::point_set_degeneracy(c.src, "source");
    if (degenerate.empty()) degenerate = geometry::point_set_degeneracy(c.tgt, "target");
    if (!degenerate.empty()) {
        result.reason = "ransac: all " + degenerate + " (the rotation is undetermined)";
        return result;
    }

    const Soa soa = make_soa(c);
    const float tau2 = float(options.inlier_threshold * options.inlier_threshold);
    const double ratio2 = options.edge_length_ratio * options.edge_length_ratio;
    Rng rng(options.seed);

    std::vector<std::array<std::uint32_t, 3>> samples(kBlock);
    std::vector<Eigen::Matrix4d> hypotheses(kBlock);
    std::vector<int> scores(kBlock);
    int best_score = -1, done = 0, limit = options.max_iterations;
    Eigen::Matrix4d best_T = Eigen::Matrix4d::Identity();
    while (done < limit) {
        const int nb = std::min(kBlock, limit - done);
        for (int b = 0; b < nb; ++b) samples[std::size_t(b)] = draw_triple(rng, n);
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
            }
        }
        done += nb;
        if (best_score > 0) {
            const double need = required_iterations(std::size_t(best_score), n, options.confidence);
            if (need < double(limit)) limit = std::max(done, int(std::ceil(need)));
        }
    }
    result.iterations = done;
    if (best_score < 0) {
        result.reason = "ransac: no sample of " + std::to_string(done) +
                        " passed the edge-length and shape checks";
        return result;
    }

    std::size_t count = 0;
    std::vector<std::uint8_t> mask = labels_of(c, best_T, options.inlier_threshold, &count);
    for (int r = 0; r < options.refine_iterations && count >= 3; ++r) {
        std::vector<double> w(mask.begin(), mask.end());
        const geometry::ProcrustesResult fit = geometry::weighted_procrustes(c.src, c.tgt, &w);
        if (!fit.valid) break;
        std::size_t refit_count = 0;
        std::vector<std::uint8_t> refit_mask =
            labels_of(c, fit.T_tgt_src, options.inlier_threshold, &refit_count);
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
    if (count < 3) {
        result.reason = "ransac: the best hypothesis has " + std::to_string(count) +
                        " inliers at " + std::to_string(options.inlier_threshold) +
                        " m; need at least 3";
        return result;
    }
    result.valid = true;
    return result;
}

}  // namespace gmf::estimators
