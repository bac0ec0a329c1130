// SPDX-License-Identifier: MIT
// Exact nearest-neighbour search: one API over nanoflann for 3-D points (voxel neighbourhoods,
// ICP-style lookups) and for float descriptors of any dimension (FPFH matching, spec §6).
// nanoflann stays in the .cpp (it is a private dependency of gmf_core), hence the pimpl.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <vector>

namespace gmf::geometry {

// N x D descriptors, one row per point (row-major, so a row is a contiguous float[D]).
using Descriptors = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// A k-d tree over 3-D points. Keeps a reference: `pts` must outlive the tree and stay unchanged.
// All queries are const and safe to run from several threads at once.
class KDTree3 {
   public:
    explicit KDTree3(const std::vector<Eigen::Vector3d>& pts);
    ~KDTree3();
    KDTree3(KDTree3&&) noexcept;
    KDTree3& operator=(KDTree3&&) noexcept;
    KDTree3(const KDTree3&) = delete;
    KDTree3& operator=(const KDTree3&) = delete;

    std::size_t size() const;

    // The min(k, size()) nearest points: indices and squared distances, sorted ascending.
    // k < 1 throws InvalidArgument.
    void knn(const Eigen::Vector3d& q, int k, std::vector<std::int64_t>* idx,
             std::vector<double>* d2) const;

    // Index of the nearest point (-1 for an empty tree, with *d2 = +inf).
    std::int64_t nearest(const Eigen::Vector3d& q, double* d2 = nullptr) const;

    // Every point with ||p - q|| <= r (r in metres, not squared), sorted by distance.
    void radius(const Eigen::Vector3d& q, double r, std::vector<std::int64_t>* idx,
                std::vector<double>* d2) const;

    // The min(max_nn, #points with ||p - q|| < r) nearest points, sorted ascending: the
    // neighbourhood of Open3D's KDTreeSearchParamHybrid(r, max_nn) (normals and FPFH, spec §6).
    // Returns their number; idx/d2 are resized to it, so buffers reused across calls do not
    // reallocate. r must be finite and >= 0 and max_nn >= 1, else InvalidArgument.
    std::size_t hybrid(const Eigen::Vector3d& q, double r, int max_nn,
                       std::vector<std::uint32_t>* idx, std::vector<double>* d2) const;

   private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

// A k-d tree over descriptor rows (squared L2 distance, in float). Copies the descriptors, so the
// argument may be a temporary. Queries point at D contiguous floats.
class FeatureKDTree {
   public:
    explicit FeatureKDTree(const Descriptors& f);
    ~FeatureKDTree();
    FeatureKDTree(FeatureKDTree&&) noexcept;
    FeatureKDTree& operator=(FeatureKDTree&&) noexcept;
    FeatureKDTree(const FeatureKDTree&) = delete;
    FeatureKDTree& operator=(const FeatureKDTree&) = delete;

    std::size_t size() const;
    int dim() const;

    // Index of the nearest row (-1 for an empty tree, with *d2 = +inf).
    std::int64_t nearest(const float* q, float* d2 = nullptr) const;

    // The min(k, size()) nearest rows, sorted ascending; k < 1 throws InvalidArgument.
    void knn(const float* q, int k, std::vector<std::int64_t>* idx, std::vector<float>* d2) const;

   private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

}  // namespace gmf::geometry
