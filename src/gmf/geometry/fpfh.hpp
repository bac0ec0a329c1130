// SPDX-License-Identifier: MIT
// FPFH descriptors (Rusu et al. 2009) as Open3D defines them, with the 3DMatch settings of
// spec §6: voxel 0.05 m, normals r 0.10 m / 30 nn, feature r 0.25 m / 100 nn, L2-normalised rows.
#pragma once

#include "gmf/core/point_cloud.hpp"
#include "gmf/geometry/kdtree.hpp"

namespace gmf::geometry {

// FPFH histograms have 3 x 11 bins.
constexpr int kFPFHDim = 33;

struct FPFHOptions {
    double voxel_size = 0.05;     // m; keypoints = voxel centroids; 0 keeps the cloud as is
    double normal_radius = 0.10;  // m
    int normal_max_nn = 30;
    double feature_radius = 0.25;  // m
    int feature_max_nn = 100;
    bool l2_normalize = true;  // unit-length rows (an all-zero row, an isolated point, stays zero)

    // PointDSC's radii for a voxel v: normals within 2v, features within 5v (spec §6: 0.05 m for
    // 3DMatch, 0.3 m for KITTI).
    static FPFHOptions for_voxel(double voxel_size);

    // Throws InvalidArgument naming the field: voxel_size finite >= 0, radii finite > 0,
    // max_nn >= 3.
    void validate() const;
};

// Keypoints and their descriptors; features.rows() == cloud.size(), features.cols() == kFPFHDim.
struct Keypoints {
    PointCloud cloud;
    Descriptors features;
};

// FPFH of every point of a cloud that already has normals (N x 33, float). Only the feature_*
// and l2_normalize fields are used; L2 normalisation is over the whole 33-d row (spec §6), after
// the raw histogram is complete. No normals, a non-finite point or normal, or an empty cloud throw
// InvalidArgument.
//
// Open3D's definition (ComputeFPFHFeature), computed by our own code: the neighbourhood of a point
// is the up to feature_max_nn nearest points closer than feature_radius; its SPFH holds the
// (theta, alpha, phi) Darboux-frame angles to each neighbour in 3 x 11 bins, each part summing to
// 100; its FPFH is its own SPFH plus the 1/d^2-weighted mean of its neighbours' SPFHs (rescaled to
// sum 100 per part), so each raw part sums to 200. A point without neighbours gets a zero row.
// One neighbour search per point (Open3D does two), in parallel; the result does not depend on the
// thread count. Given the same normals it equals Open3D's to float round-off
// (tests/geometry/fpfh_test.cpp). Like any histogram it is discontinuous: a pair angle on a bin
// edge, or a pair whose two normals make almost the same angle with the line between them (the
// frame then changes ends), can move a count under a perturbation of ~1e-8.
Descriptors compute_fpfh(const PointCloud& cloud_with_normals, const FPFHOptions& options = {});

namespace detail {
// compute_fpfh with its memory bound as a parameter: the neighbour lists are kept between the
// two passes only while points x min(feature_max_nn, points) <= max_stored_neighbours (12 bytes
// an entry; compute_fpfh uses 2^23), else the second pass searches again. Same result either way.
Descriptors compute_fpfh(const PointCloud& cloud_with_normals, const FPFHOptions& options,
                         std::size_t max_stored_neighbours);

// compute_fpfh through Open3D's ComputeFPFHFeature: the reference of the tests and the baseline of
// bench/gmf_bench.cpp. Same arguments, checks and normalisation.
Descriptors compute_fpfh_open3d(const PointCloud& cloud_with_normals,
                                const FPFHOptions& options = {});
}  // namespace detail

// The full spec §6 recipe on a raw cloud: voxel downsampling -> normals (oriented towards the
// origin, the sensor of a 3DMatch fragment) -> FPFH. Colours survive as voxel averages. Throws
// InvalidArgument for an empty or non-finite cloud, or when fewer than kMinKeypoints remain.
constexpr std::size_t kMinKeypoints = 3;
Keypoints fpfh_keypoints(const PointCloud& raw, const FPFHOptions& options = {});

}  // namespace gmf::geometry
