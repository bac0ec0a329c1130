// SPDX-License-Identifier: MIT
#include "gmf/geometry/fpfh.hpp"

#include <open3d/geometry/KDTreeSearchParam.h>
#include <open3d/geometry/PointCloud.h>
#include <open3d/pipelines/registration/Feature.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "gmf/core/error.hpp"
#include "gmf/geometry/kdtree.hpp"
#include "gmf/geometry/normals.hpp"
#include "gmf/geometry/voxel.hpp"

namespace gmf::geometry {
namespace {

void check_cloud(const PointCloud& cloud, const char* what) {
    if (cloud.empty()) throw InvalidArgument(std::string(what) + ": the cloud is empty");
    try {
        validate_point_cloud(cloud, what);
    } catch (const FormatError& e) {
        throw InvalidArgument(e.what());
    }
}

// compute_fpfh's extra requirement: normals, all finite (a NaN angle has no bin).
void check_normals(const PointCloud& cloud, const char* what) {
    if (!cloud.has_normals()) {
        throw InvalidArgument(std::string(what) +
                              ": the cloud has no normals (call estimate_normals)");
    }
    for (std::size_t i = 0; i < cloud.size(); ++i) {
        if (!cloud.normals[i].allFinite()) {
            throw InvalidArgument(std::string(what) + ": normal " + std::to_string(i) +
                                  " is not finite");
        }
    }
}

constexpr int kBins = 11;

// Neighbour lists are kept between the SPFH and the FPFH pass (one search per point instead of
// two) while the table stays below this many entries (12 bytes each, ~100 MB); larger inputs,
// such as unsubsampled fragments, search again in the second pass.
constexpr std::size_t kMaxStoredNeighbours = std::size_t(1) << 23;

int clamp_bin(double x) {
    const int b = int(std::floor(x));
    return b < 0 ? 0 : (b >= kBins ? kBins - 1 : b);
}

// Open3D puts the frame at the second point iff acos(c1) > acos(c2), c = |cos| of the angle
// between normal and line. acos is decreasing, so that is c1 < c2, except that when c1 and c2
// are a few ulps apart both acos may round to the same double and Open3D keeps the first point.
// Such near-ties are common (neighbours on a plane share almost the same normal), so they are
// decided by acos itself; |d acos / dc| >= 1 makes any gap above 1e-14 decisive without it.
bool frame_at_second(double c1, double c2) {
    if (std::abs(c2 - c1) <= 1e-14) return std::acos(c1) > std::acos(c2);
    return c1 < c2;
}

// Adds the pair feature of (p, n) -> (q, m) to a 33-bin SPFH with weight `incr`. The Darboux
// frame sits at the end whose normal is closer to parallel with the connecting line, v = d x u,
// w = u x v (Open3D's signs); a zero-length pair or one whose line is parallel to u counts as
// (0, 0, 0), the middle bin of each part, as in Open3D.
void add_pair(const Eigen::Vector3d& p, const Eigen::Vector3d& n, const Eigen::Vector3d& q,
              const Eigen::Vector3d& m, double incr, double* hist) {
    double theta = 0.0, alpha = 0.0, phi = 0.0;
    Eigen::Vector3d d = q - p;
    const double len = d.norm();
    if (len > 0.0) {
        const double a1 = n.dot(d) / len, a2 = m.dot(d) / len;
        const Eigen::Vector3d* u = &n;
        const Eigen::Vector3d* other = &m;
        double phi_candidate = a1;
        if (frame_at_second(std::abs(a1), std::abs(a2))) {
            u = &m;
            other = &n;
            d = -d;
            phi_candidate = -a2;
        }
        Eigen::Vector3d v = d.cross(*u);
        const double v_len = v.norm();
        if (v_len > 0.0) {
            v /= v_len;
            const Eigen::Vector3d w = u->cross(v);
            alpha = v.dot(*other);
            theta = std::atan2(w.dot(*other), u->dot(*other));
            phi = phi_candidate;
        }
    }
    // The same expressions as Open3D's binning, so that values on a bin edge fall alike.
    hist[clamp_bin(11 * (theta + M_PI) / (2.0 * M_PI))] += incr;
    hist[kBins + clamp_bin(11 * (alpha + 1.0) * 0.5)] += incr;
    hist[2 * kBins + clamp_bin(11 * (phi + 1.0) * 0.5)] += incr;
}

// Row i of the output: the raw histogram, optionally scaled to unit length, in float.
void store_row(const double* h, bool l2_normalize, Descriptors* out, Eigen::Index i) {
    double scale = 1.0;
    if (l2_normalize) {
        double sq = 0.0;
        for (int b = 0; b < kFPFHDim; ++b) sq += h[b] * h[b];
        scale = sq > 0.0 ? 1.0 / std::sqrt(sq) : 0.0;
    }
    for (int b = 0; b < kFPFHDim; ++b) (*out)(i, b) = float(h[b] * scale);
}

}  // namespace

Descriptors compute_fpfh(const PointCloud& cloud_with_normals, const FPFHOptions& options) {
    return detail::compute_fpfh(cloud_with_normals, options, kMaxStoredNeighbours);
}

namespace detail {

Descriptors compute_fpfh(const PointCloud& cloud_with_normals, const FPFHOptions& options,
                         std::size_t max_stored_neighbours) {
    options.validate();
    check_cloud(cloud_with_normals, "compute_fpfh");
    check_normals(cloud_with_normals, "compute_fpfh");
    const std::vector<Eigen::Vector3d>& pts = cloud_with_normals.points;
    const std::vector<Eigen::Vector3d>& nrm = cloud_with_normals.normals;
    const std::size_t n = pts.size();
    const auto ni = std::int64_t(n);
    const double r = options.feature_radius;
    const int max_nn = options.feature_max_nn;
    const KDTree3 tree(pts);

    const std::size_t stride = std::min<std::size_t>(std::size_t(max_nn), n);
    const bool keep = n * stride <= max_stored_neighbours;
    std::vector<std::uint32_t> table_idx(keep ? n * stride : 0);
    std::vector<double> table_d2(keep ? n * stride : 0);
    std::vector<std::uint32_t> count(n, 0);
    std::vector<double> spfh(n * kFPFHDim, 0.0);
    Descriptors out(Eigen::Index(n), kFPFHDim);

#pragma omp parallel
    {
        std::vector<std::uint32_t> idx;
        std::vector<double> d2;
        // SPFH: the pair features from each point to its neighbours. The first hit is the point
        // itself (distance 0), as Open3D assumes too.
#pragma omp for schedule(dynamic, 64)
        for (std::int64_t i = 0; i < ni; ++i) {
            const auto k = std::size_t(i);
            const std::size_t c = tree.hybrid(pts[k], r, max_nn, &idx, &d2);
            count[k] = std::uint32_t(c);
            if (keep) {
                std::copy(idx.begin(), idx.end(), table_idx.begin() + std::ptrdiff_t(k * stride));
                std::copy(d2.begin(), d2.end(), table_d2.begin() + std::ptrdiff_t(k * stride));
            }
            if (c < 2) continue;
            const double incr = 100.0 / double(c - 1);
            double* h = &spfh[k * kFPFHDim];
            for (std::size_t j = 1; j < c; ++j)
                add_pair(pts[k], nrm[k], pts[idx[j]], nrm[idx[j]], incr, h);
        }
        // FPFH: own SPFH + the 1/d^2-weighted neighbours' SPFHs, each part rescaled to sum 100.
#pragma omp for schedule(dynamic, 64)
        for (std::int64_t i = 0; i < ni; ++i) {
            const auto k = std::size_t(i);
            double h[kFPFHDim] = {};
            const std::uint32_t* nb_idx;
            const double* nb_d2;
            std::size_t c = count[k];
            if (keep) {
                nb_idx = &table_idx[k * stride];
                nb_d2 = &table_d2[k * stride];
            } else {
                c = tree.hybrid(pts[k], r, max_nn, &idx, &d2);
                nb_idx = idx.data();
                nb_d2 = d2.data();
            }
            if (c >= 2) {
                for (std::size_t j = 1; j < c; ++j) {
                    if (nb_d2[j] == 0.0) continue;  // a duplicate point has no defined weight
                    const double w = 1.0 / nb_d2[j];
                    const double* s = &spfh[std::size_t(nb_idx[j]) * kFPFHDim];
                    for (int b = 0; b < kFPFHDim; ++b) h[b] += w * s[b];
                }
                const double* own = &spfh[k * kFPFHDim];
                for (int part = 0; part < 3; ++part) {
                    double sum = 0.0;
                    for (int b = part * kBins; b < (part + 1) * kBins; ++b) sum += h[b];
                    const double scale = sum != 0.0 ? 100.0 / sum : 1.0;
                    for (int b = part * kBins; b < (part + 1) * kBins; ++b) {
                        h[b] = h[b] * scale + own[b];
                    }
                }
            }
            store_row(h, options.l2_normalize, &out, Eigen::Index(i));
        }
    }
    return out;
}

Descriptors compute_fpfh_open3d(const PointCloud& cloud_with_normals, const FPFHOptions& options) {
    options.validate();
    check_cloud(cloud_with_normals, "compute_fpfh_open3d");
    check_normals(cloud_with_normals, "compute_fpfh_open3d");
    open3d::geometry::PointCloud o3d;
    o3d.points_ = cloud_with_normals.points;
    o3d.normals_ = cloud_with_normals.normals;
    const auto feature = open3d::pipelines::registration::ComputeFPFHFeature(
        o3d,
        open3d::geometry::KDTreeSearchParamHybrid(options.feature_radius, options.feature_max_nn));
    // Open3D stores features column-major as 33 x N: column j is point j's histogram.
    const Eigen::MatrixXd& data = feature->data_;
    Descriptors out(data.cols(), kFPFHDim);
    for (Eigen::Index j = 0; j < data.cols(); ++j) {
        store_row(data.col(j).data(), options.l2_normalize, &out, j);
    }
    return out;
}

}  // namespace detail

Keypoints fpfh_keypoints(const PointCloud& raw, const FPFHOptions& options) {
    options.validate();
    check_cloud(raw, "fpfh_keypoints");
    Keypoints kp;
    kp.cloud = options.voxel_size > 0.0 ? voxel_down_sample(raw, options.voxel_size) : raw;
    if (kp.cloud.size() < kMinKeypoints) {
        throw InvalidArgument("fpfh_keypoints: " + std::to_string(kp.cloud.size()) +
                              " keypoints after voxel downsampling at " +
                              std::to_string(options.voxel_size) + " m (from " +
                              std::to_string(raw.size()) + " points); need at least " +
                              std::to_string(kMinKeypoints));
    }
    NormalOptions normal_options;
    normal_options.radius = options.normal_radius;
    normal_options.max_nn = options.normal_max_nn;
    estimate_normals(kp.cloud, normal_options);
    kp.features = compute_fpfh(kp.cloud, options);
    return kp;
}

}  // namespace gmf::geometry
