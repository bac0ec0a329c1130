// SPDX-License-Identifier: MIT
// Kernel regions and kernel maps: which input site feeds which output site through which kernel
// offset (issue 3 item 4; MinkowskiEngine's kernel_region and kernel_map, re-derived from its
// documented behaviour). Torch-free integer work on the CPU.
#pragma once

#include <cstdint>
#include <vector>

#include "gmf/models/sparse/coordinates.hpp"

namespace gmf::models::sparse {

// A hyper-cube kernel (MinkowskiEngine's RegionType.HYPER_CUBE).
struct KernelRegion {
    std::vector<int64_t> kernel_size;  // D entries, >= 1
    std::vector<int64_t> dilation;     // D entries, >= 1

    KernelRegion(int dimension, int64_t size, int64_t dilation_ = 1);
    int dimension() const { return static_cast<int>(kernel_size.size()); }
    int64_t volume() const;
    // The spatial offset of kernel index k for a tensor stride s. Axis 0 varies fastest; an odd
    // size is centred, (i − ⌊n/2⌋)·dilation·s, an even one is not, i·dilation·s (ME's order and
    // rule, so ME kernels [K, C_in, C_out] index the same offsets).
    void offset(int64_t k, const std::vector<int64_t>& tensor_stride, int64_t* out) const;
};

// Index pairs grouped by kernel offset: pair p says in row in[p] contributes to out row out[p]
// through offset k, for p in [begin[k], begin[k + 1]). Within one offset the pairs are sorted by
// out row; the order does not depend on the thread count.
struct KernelMap {
    int64_t volume = 0;
    std::vector<int64_t> begin;  // volume + 1
    std::vector<int64_t> in;
    std::vector<int64_t> out;
    int64_t num_pairs() const { return static_cast<int64_t>(in.size()); }
};

// For each out row o and offset k: the in row at o + region.offset(k, in.tensor_stride), when it
// exists (ME's kernel_map for a convolution).
KernelMap kernel_map(const CoordinateSet& in, const CoordinateSet& out, const KernelRegion& region);

// The same pairs with in and out exchanged, for a transposed convolution (ME builds the map of a
// transposed convolution as the map of the strided convolution it undoes, with in/out swapped).
// The pairs of each offset are re-sorted by their new out row.
KernelMap swap_in_out(const KernelMap& map);

}  // namespace gmf::models::sparse
