// SPDX-License-Identifier: MIT
// Exact nearest descriptor by a SIMD scan over every row: the search that FPFH matching (spec §6)
// runs for every keypoint. Hand-written because in 33 dimensions a k-d tree barely prunes and
// pays for its branches (bench/gmf_bench.cpp BM_Match, BM_MatchKDTree): scanning 16 rows per
// instruction in a transposed layout is several times faster, and the synthetic stream of
// `gmf train --stream` spends most of its time here.
//
// Same answers as FeatureKDTree (kdtree.hpp): every squared distance is the float expression
// nanoflann's L2_Adaptor evaluates, in the same order, (((d0² + d1²) + d2²) + d3²) summed over
// groups of four dimensions, then the remaining ones. Ties in distance go to the lowest row; the
// tree keeps the first row its traversal meets, so the two may differ only between rows at
// exactly the same distance.
#pragma once

#include <cstdint>
#include <vector>

#include "gmf/geometry/kdtree.hpp"

namespace gmf::geometry {

class DescriptorScan {
   public:
    // Copies `refs` into 16-row column blocks. NaN or Inf in `refs` throws InvalidArgument.
    explicit DescriptorScan(const Descriptors& refs);

    std::size_t size() const { return rows_; }
    int dim() const { return dim_; }

    // For each query row, the index of the nearest reference row (-1 when there are none) and,
    // when d2 is given, its squared distance (+inf when there are none). With `only`, queries
    // whose entry is 0 are skipped (index -1). Queries must have dim() columns and be finite,
    // else InvalidArgument. Runs on the OpenMP threads; the result does not depend on their number.
    std::vector<std::int64_t> nearest(const Descriptors& queries, std::vector<float>* d2 = nullptr,
                                      const std::vector<std::uint8_t>* only = nullptr) const;

   private:
    std::size_t rows_ = 0;
    int dim_ = 0;
    // Block b, dimension d, lane l (row 16 b + l) at blocks_[(b * dim_ + d) * 16 + l]; rows past
    // the end are NaN, so they are never nearer than anything.
    std::vector<float> blocks_;
};

}  // namespace gmf::geometry
