// SPDX-License-Identifier: MIT
// Sparse coordinate sets, quantisation and strided coordinates: the index side of the
// generalised sparse convolution (issue 3 item 4; MinkowskiEngine's CoordinateMap and
// kernel_region, re-derived from its documented behaviour). Torch-free: these are integer
// operations on the CPU; the convolution moves the resulting index lists to the feature device.
#pragma once

#include <cstdint>
#include <vector>

namespace gmf::models::sparse {

// M unique integer rows [batch, x_1..x_D] at a tensor stride: every x_d is a multiple of
// tensor_stride[d]. The row order is the order in which rows were first seen.
struct CoordinateSet {
    int dimension = 0;                   // D, the spatial dimension (any D >= 1)
    std::vector<int64_t> tensor_stride;  // D entries, >= 1
    std::vector<int32_t> coords;         // size() × (1 + D), row-major

    int columns() const { return dimension + 1; }
    int64_t size() const {
        return dimension > 0 ? static_cast<int64_t>(coords.size()) / columns() : 0;
    }
    const int32_t* row(int64_t i) const { return coords.data() + i * columns(); }
    // Per column, the smallest and largest value (INT32_MAX / INT32_MIN for an empty set).
    void bounds(std::vector<int64_t>& lo, std::vector<int64_t>& hi) const;
    // Throws InvalidArgument naming `what` when shapes, strides or alignment are wrong or a row
    // repeats.
    void validate(const char* what) const;
};

// Points to voxels. DGR quantises with floor(x / voxel_size) per axis in double precision
// (reference: preprocess() of core/deep_global_registration.py and ME.utils.sparse_quantize).
struct Quantization {
    CoordinateSet coordinates;          // unique voxels, tensor stride 1, first-occurrence order
    std::vector<int64_t> unique_index;  // [M] the first input point of each voxel
    std::vector<int64_t> inverse;       // [N] the voxel of each input point
};

// points: n × dimension row-major (metres); batch: n batch indices >= 0, or nullptr for all 0.
// Throws InvalidArgument for a voxel size that is not finite > 0, non-finite points or voxel
// indices outside int32.
Quantization quantize(const double* points, const int64_t* batch, int64_t n, int dimension,
                      double voxel_size);

// Integer rows (n × (1 + dimension)) to unique rows at stride 1, first-occurrence order.
Quantization unique_rows(const std::vector<int32_t>& rows, int dimension);

// The coarser set for a convolution of stride `stride` (per axis): tensor stride
// in.tensor_stride · stride, rows floor(x / s) · s with s the new tensor stride, deduplicated in
// first-occurrence order (ME's stride_coordinate).
CoordinateSet strided(const CoordinateSet& in, const std::vector<int64_t>& stride);

// floor(a / b) for b > 0, also for negative a.
inline int64_t floor_div(int64_t a, int64_t b) {
    const int64_t q = a / b;
    return (a % b != 0 && a < 0) ? q - 1 : q;
}

}  // namespace gmf::models::sparse
