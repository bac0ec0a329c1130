// SPDX-License-Identifier: MIT
#include "gmf/geometry/kdtree.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <nanoflann.hpp>
#include <string>
#include <utility>

#include "gmf/core/error.hpp"

namespace gmf::geometry {
namespace {

// nanoflann indexes with 32-bit ids: clouds and descriptor sets stay far below 4e9 rows, and the
// narrower id halves the tree's index array.
using Id = std::uint32_t;

// Leaf sizes from a sweep on 3DMatch fragments (bench/geometry_bench.cpp): small leaves for 3-D
// radius queries, larger ones for 33-D descriptors where deep trees stop pruning.
constexpr std::size_t kLeafSize3 = 10;
constexpr std::size_t kLeafSizeFeature = 16;

struct PointAdaptor {
    const std::vector<Eigen::Vector3d>* pts;
    std::size_t kdtree_get_point_count() const { return pts->size(); }
    double kdtree_get_pt(Id i, std::size_t d) const { return (*pts)[i][Eigen::Index(d)]; }
    template <class BBox>
    bool kdtree_get_bbox(BBox&) const {
        return false;
    }
};

struct FeatureAdaptor {
    Descriptors f;
    std::size_t kdtree_get_point_count() const { return std::size_t(f.rows()); }
    float kdtree_get_pt(Id i, std::size_t d) const { return f(Eigen::Index(i), Eigen::Index(d)); }
    template <class BBox>
    bool kdtree_get_bbox(BBox&) const {
        return false;
    }
};

using Tree3 = nanoflann::KDTreeSingleIndexAdaptor<
    nanoflann::L2_Simple_Adaptor<double, PointAdaptor, double, Id>, PointAdaptor, 3, Id>;
using TreeF =
    nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Adaptor<float, FeatureAdaptor, float, Id>,
                                        FeatureAdaptor, -1, Id>;

void check_k(int k, const char* what) {
    if (k < 1)
        throw InvalidArgument(std::string(what) + ": k = " + std::to_string(k) + ": must be >= 1");
}

}  // namespace

struct KDTree3::Impl {
    PointAdaptor adaptor;
    Tree3 tree;
    explicit Impl(const std::vector<Eigen::Vector3d>& pts)
        : adaptor{&pts}, tree(3, adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(kLeafSize3)) {}
};

KDTree3::KDTree3(const std::vector<Eigen::Vector3d>& pts) : impl_(std::make_unique<Impl>(pts)) {}
KDTree3::~KDTree3() = default;
KDTree3::KDTree3(KDTree3&&) noexcept = default;
KDTree3& KDTree3::operator=(KDTree3&&) noexcept = default;

std::size_t KDTree3::size() const { return impl_->adaptor.pts->size(); }

void KDTree3::knn(const Eigen::Vector3d& q, int k, std::vector<std::int64_t>* idx,
                  std::vector<double>* d2) const {
    check_k(k, "KDTree3::knn");
    const std::size_t kk = std::min<std::size_t>(std::size_t(k), size());
    std::vector<Id> ids(kk);
    std::vector<double> dist(kk);
    const std::size_t found =
        kk == 0 ? 0 : impl_->tree.knnSearch(q.data(), kk, ids.data(), dist.data());
    idx->assign(ids.begin(), ids.begin() + std::ptrdiff_t(found));
    dist.resize(found);
    *d2 = std::move(dist);
}

std::int64_t KDTree3::nearest(const Eigen::Vector3d& q, double* d2) const {
    Id id = 0;
    double dist = std::numeric_limits<double>::infinity();
    if (size() == 0 || impl_->tree.knnSearch(q.data(), 1, &id, &dist) == 0) {
        if (d2) *d2 = std::numeric_limits<double>::infinity();
        return -1;
    }
    if (d2) *d2 = dist;
    return std::int64_t(id);
}

void KDTree3::radius(const Eigen::Vector3d& q, double r, std::vector<std::int64_t>* idx,
                     std::vector<double>* d2) const {
    if (!(r >= 0.0) || !std::isfinite(r)) {
        throw InvalidArgument("KDTree3::radius: r = " + std::to_string(r) +
                              ": must be finite and >= 0");
    }
    idx->clear();
    d2->clear();
    if (size() == 0) return;
    std::vector<std::pair<Id, double>> hits;
    // nanoflann's L2 metric works in squared distances, so the radius is squared too.
    impl_->tree.radiusSearch(q.data(), r * r, hits, nanoflann::SearchParams(32, 0.0f, true));
    idx->reserve(hits.size());
    d2->reserve(hits.size());
    for (const auto& h : hits) {
        idx->push_back(std::int64_t(h.first));
        d2->push_back(h.second);
    }
}

std::size_t KDTree3::hybrid(const Eigen::Vector3d& q, double r, int max_nn,
                            std::vector<std::uint32_t>* idx, std::vector<double>* d2) const {
    check_k(max_nn, "KDTree3::hybrid");
    if (!(r >= 0.0) || !std::isfinite(r)) {
        throw InvalidArgument("KDTree3::hybrid: r = " + std::to_string(r) +
                              ": must be finite and >= 0");
    }
    const std::size_t kk = std::min<std::size_t>(std::size_t(max_nn), size());
    idx->resize(kk);
    d2->resize(kk);
    if (kk == 0) return 0;
    nanoflann::KNNResultSet<double, Id> result(kk);
    result.init(idx->data(), d2->data());
    // Seeding the worst slot with r^2 turns the k-NN search into "k-NN within r": the tree only
    // descends where a point closer than r can be, and farther points are never inserted.
    (*d2)[kk - 1] = r * r;
    impl_->tree.findNeighbors(result, q.data(), nanoflann::SearchParams(32, 0.0f, true));
    const std::size_t found = result.size();
    idx->resize(found);
    d2->resize(found);
    return found;
}

struct FeatureKDTree::Impl {
    FeatureAdaptor adaptor;
    TreeF tree;
    explicit Impl(const Descriptors& f)
        : adaptor{f},
          tree(std::size_t(f.cols()), adaptor,
               nanoflann::KDTreeSingleIndexAdaptorParams(kLeafSizeFeature)) {}
};

FeatureKDTree::FeatureKDTree(const Descriptors& f) {
    if (f.rows() > 0 && f.cols() < 1)
        throw InvalidArgument("FeatureKDTree: descriptors have 0 columns");
    if (!f.allFinite()) throw InvalidArgument("FeatureKDTree: descriptors contain NaN or Inf");
    impl_ = std::make_unique<Impl>(f);
}
FeatureKDTree::~FeatureKDTree() = default;
FeatureKDTree::FeatureKDTree(FeatureKDTree&&) noexcept = default;
FeatureKDTree& FeatureKDTree::operator=(FeatureKDTree&&) noexcept = default;

std::size_t FeatureKDTree::size() const { return std::size_t(impl_->adaptor.f.rows()); }
int FeatureKDTree::dim() const { return int(impl_->adaptor.f.cols()); }

std::int64_t FeatureKDTree::nearest(const float* q, float* d2) const {
    Id id = 0;
    float dist = std::numeric_limits<float>::infinity();
    if (size() == 0 || impl_->tree.knnSearch(q, 1, &id, &dist) == 0) {
        if (d2) *d2 = std::numeric_limits<float>::infinity();
        return -1;
    }
    if (d2) *d2 = dist;
    return std::int64_t(id);
}

void FeatureKDTree::knn(const float* q, int k, std::vector<std::int64_t>* idx,
                        std::vector<float>* d2) const {
    check_k(k, "FeatureKDTree::knn");
    const std::size_t kk = std::min<std::size_t>(std::size_t(k), size());
    std::vector<Id> ids(kk);
    std::vector<float> dist(kk);
    const std::size_t found = kk == 0 ? 0 : impl_->tree.knnSearch(q, kk, ids.data(), dist.data());
    idx->assign(ids.begin(), ids.begin() + std::ptrdiff_t(found));
    dist.resize(found);
    *d2 = std::move(dist);
}

}  // namespace gmf::geometry
