// SPDX-License-Identifier: MIT
#include "gmf/geometry/descriptor_scan.hpp"

#include <cstring>
#include <limits>
#include <string>

#include "gmf/core/error.hpp"

// The distances must be bit-identical to nanoflann's, so no multiply-add may be fused here:
// CMakeLists.txt builds this file (and kdtree.cpp) with -ffp-contract=off.

namespace gmf::geometry {
namespace {

constexpr int kLanes = 16;    // rows per block
constexpr int kQueries = 4;   // queries scanned together, so each block is loaded once for four

// GCC vector extensions: one source, compiled below for AVX-512, AVX2 and the x86-64 baseline.
using V = float __attribute__((vector_size(kLanes * sizeof(float))));
using VI = std::int32_t __attribute__((vector_size(kLanes * sizeof(std::int32_t))));

// An unaligned load (an out-parameter: returning a 64-byte vector would change the baseline ABI).
inline void load(V& v, const float* p) { std::memcpy(&v, p, sizeof v); }

// For kQueries queries (q[k] points at dim floats), the nearest row of the blocks: per lane the
// lowest row among that lane's minima (blocks run in row order and only a strictly smaller
// distance replaces), then the lowest row among the lanes' minima.
__attribute__((target_clones("avx512f", "avx2", "default"))) void scan_blocks(
    const float* blocks, std::int64_t num_blocks, int dim, const float* const* q, float* best_d2,
    std::int64_t* best_row) {
    const float none = std::numeric_limits<float>::max();  // nanoflann's initial worst distance
    V best[kQueries];
    VI best_id[kQueries];
    VI lane;
    for (int l = 0; l < kLanes; ++l) lane[l] = l;
    for (int k = 0; k < kQueries; ++k) {
        best[k] = V{} + none;
        best_id[k] = VI{} - 1;
    }
    for (std::int64_t b = 0; b < num_blocks; ++b) {
        const float* block = blocks + b * dim * kLanes;
        V acc[kQueries];
        for (int k = 0; k < kQueries; ++k) acc[k] = V{};
        int d = 0;
        // nanoflann's L2_Adaptor::evalMetric: groups of four while more than three remain.
        for (; d + 3 < dim; d += 4) {
            V r0, r1, r2, r3;
            load(r0, block + (d + 0) * kLanes);
            load(r1, block + (d + 1) * kLanes);
            load(r2, block + (d + 2) * kLanes);
            load(r3, block + (d + 3) * kLanes);
            for (int k = 0; k < kQueries; ++k) {
                const V e0 = q[k][d + 0] - r0, e1 = q[k][d + 1] - r1;
                const V e2 = q[k][d + 2] - r2, e3 = q[k][d + 3] - r3;
                acc[k] = acc[k] + (e0 * e0 + e1 * e1 + e2 * e2 + e3 * e3);
            }
        }
        for (; d < dim; ++d) {
            V r;
            load(r, block + d * kLanes);
            for (int k = 0; k < kQueries; ++k) {
                const V e = q[k][d] - r;
                acc[k] = acc[k] + e * e;
            }
        }
        const VI id = lane + std::int32_t(b * kLanes);
        for (int k = 0; k < kQueries; ++k) {
            const VI nearer = acc[k] < best[k];  // false for the NaN padding
            best[k] = nearer ? acc[k] : best[k];
            best_id[k] = nearer ? id : best_id[k];
        }
    }
    for (int k = 0; k < kQueries; ++k) {
        float d2 = none;
        std::int64_t row = -1;
        for (int l = 0; l < kLanes; ++l) {
            const std::int64_t r = best_id[k][l];
            if (r >= 0 && (best[k][l] < d2 || (best[k][l] == d2 && r < row))) {
                d2 = best[k][l];
                row = r;
            }
        }
        best_d2[k] = row < 0 ? std::numeric_limits<float>::infinity() : d2;
        best_row[k] = row;
    }
}

}  // namespace

DescriptorScan::DescriptorScan(const Descriptors& refs)
    : rows_(std::size_t(refs.rows())), dim_(int(refs.cols())) {
    if (!refs.allFinite()) throw InvalidArgument("DescriptorScan: descriptors contain NaN or Inf");
    if (refs.rows() >= std::numeric_limits<std::int32_t>::max() - kLanes) {
        throw InvalidArgument("DescriptorScan: " + std::to_string(refs.rows()) +
                              " descriptors; at most 2^31 - 17 are supported");
    }
    const std::size_t num_blocks = (rows_ + kLanes - 1) / kLanes;
    blocks_.assign(num_blocks * std::size_t(dim_) * kLanes,
                   std::numeric_limits<float>::quiet_NaN());
    for (std::size_t i = 0; i < rows_; ++i) {
        const std::size_t b = i / kLanes, l = i % kLanes;
        for (int d = 0; d < dim_; ++d) {
            blocks_[(b * std::size_t(dim_) + std::size_t(d)) * kLanes + l] =
                refs(Eigen::Index(i), d);
        }
    }
}

std::vector<std::int64_t> DescriptorScan::nearest(const Descriptors& queries,
                                                  std::vector<float>* d2,
                                                  const std::vector<std::uint8_t>* only) const {
    if (queries.rows() > 0 && queries.cols() != dim_) {
        throw InvalidArgument("DescriptorScan::nearest: queries are " +
                              std::to_string(queries.cols()) + "-d, the descriptors " +
                              std::to_string(dim_) + "-d");
    }
    if (!queries.allFinite()) {
        throw InvalidArgument("DescriptorScan::nearest: queries contain NaN or Inf");
    }
    const auto n = std::int64_t(queries.rows());
    if (only && std::int64_t(only->size()) != n) {
        throw InvalidArgument("DescriptorScan::nearest: " + std::to_string(only->size()) +
                              " flags for " + std::to_string(n) + " queries");
    }
    // The queries to run, in order, so that every group of kQueries is full but the last.
    std::vector<std::int64_t> todo;
    todo.reserve(std::size_t(n));
    for (std::int64_t i = 0; i < n; ++i) {
        if (!only || (*only)[std::size_t(i)]) todo.push_back(i);
    }
    std::vector<std::int64_t> index(std::size_t(n), -1);
    if (d2) d2->assign(std::size_t(n), std::numeric_limits<float>::infinity());
    if (rows_ == 0 || todo.empty()) return index;
    const auto groups = (std::int64_t(todo.size()) + kQueries - 1) / kQueries;
    const auto num_blocks = std::int64_t((rows_ + kLanes - 1) / kLanes);
#pragma omp parallel for schedule(dynamic, 8)
    for (std::int64_t g = 0; g < groups; ++g) {
        const float* q[kQueries];
        std::int64_t id[kQueries];
        for (int k = 0; k < kQueries; ++k) {
            // A short last group repeats its last query; the repeats' answers are dropped.
            const auto t = std::min<std::int64_t>(g * kQueries + k, std::int64_t(todo.size()) - 1);
            id[k] = todo[std::size_t(t)];
            q[k] = queries.row(id[k]).data();
        }
        float best_d2[kQueries];
        std::int64_t best_row[kQueries];
        scan_blocks(blocks_.data(), num_blocks, dim_, q, best_d2, best_row);
        for (int k = 0; k < kQueries; ++k) {
            index[std::size_t(id[k])] = best_row[k];
            if (d2) (*d2)[std::size_t(id[k])] = best_d2[k];
        }
    }
    return index;
}

}  // namespace gmf::geometry
