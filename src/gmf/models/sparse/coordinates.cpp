// SPDX-License-Identifier: MIT
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "gmf/core/error.hpp"
#include "gmf/models/sparse/coordinate_hash.hpp"
#include "gmf/models/sparse/coordinates.hpp"

namespace gmf::models::sparse {

namespace {

void require_coordinates(bool ok, const char* what, const std::string& why) {
    if (!ok) throw InvalidArgument(std::string(what) + ": " + why);
}

}  // namespace

void CoordinateSet::bounds(std::vector<int64_t>& lo, std::vector<int64_t>& hi) const {
    lo.assign(static_cast<size_t>(columns()), std::numeric_limits<int32_t>::max());
    hi.assign(static_cast<size_t>(columns()), std::numeric_limits<int32_t>::min());
    for (int64_t i = 0; i < size(); ++i) {
        const int32_t* r = row(i);
        for (int c = 0; c < columns(); ++c) {
            lo[c] = std::min<int64_t>(lo[c], r[c]);
            hi[c] = std::max<int64_t>(hi[c], r[c]);
        }
    }
}

void CoordinateSet::validate(const char* what) const {
    require_coordinates(dimension >= 1, what, "dimension " + std::to_string(dimension) + " < 1");
    require_coordinates(static_cast<int>(tensor_stride.size()) == dimension, what,
                        std::to_string(tensor_stride.size()) + " tensor strides for dimension " +
                            std::to_string(dimension));
    for (int64_t s : tensor_stride) {
        require_coordinates(s >= 1, what, "tensor stride " + std::to_string(s) + " < 1");
    }
    require_coordinates(coords.size() % static_cast<size_t>(columns()) == 0, what,
                        std::to_string(coords.size()) +
                            " values is not a multiple of 1 + D = " + std::to_string(columns()));
    for (int64_t i = 0; i < size(); ++i) {
        const int32_t* r = row(i);
        require_coordinates(
            r[0] >= 0, what,
            "row " + std::to_string(i) + " has batch index " + std::to_string(r[0]));
        for (int d = 0; d < dimension; ++d) {
            require_coordinates(r[d + 1] % tensor_stride[d] == 0, what,
                                "row " + std::to_string(i) + " axis " + std::to_string(d) + ": " +
                                    std::to_string(r[d + 1]) +
                                    " is not a multiple of the tensor stride " +
                                    std::to_string(tensor_stride[d]));
        }
    }
    const Quantization u = unique_rows(coords, dimension);
    require_coordinates(u.coordinates.size() == size(), what,
                        std::to_string(size() - u.coordinates.size()) + " repeated rows");
}

Quantization unique_rows(const std::vector<int32_t>& rows, int dimension) {
    require_coordinates(dimension >= 1, "unique_rows", "dimension < 1");
    const int cols = dimension + 1;
    require_coordinates(rows.size() % static_cast<size_t>(cols) == 0, "unique_rows",
                        "row data is not a multiple of 1 + D");
    const auto n = static_cast<int64_t>(rows.size()) / cols;
    Quantization q;
    q.coordinates.dimension = dimension;
    q.coordinates.tensor_stride.assign(static_cast<size_t>(dimension), 1);
    q.inverse.resize(static_cast<size_t>(n));
    if (n == 0) return q;

    CoordinateSet all;
    all.dimension = dimension;
    all.coords = rows;
    std::vector<int64_t> lo, hi;
    all.bounds(lo, hi);
    const KeyPacking packing(lo, hi);
    CoordinateHash table(packing.words(), n);
    std::vector<uint64_t> key(static_cast<size_t>(packing.words()));
    for (int64_t i = 0; i < n; ++i) {
        const int32_t* r = all.row(i);
        packing.pack(r, key.data());
        const int64_t next = static_cast<int64_t>(q.unique_index.size());
        const int64_t id = table.insert(key.data(), next);
        if (id == next) {
            q.unique_index.push_back(i);
            q.coordinates.coords.insert(q.coordinates.coords.end(), r, r + cols);
        }
        q.inverse[static_cast<size_t>(i)] = id;
    }
    return q;
}

Quantization quantize(const double* points, const int64_t* batch, int64_t n, int dimension,
                      double voxel_size) {
    require_coordinates(std::isfinite(voxel_size) && voxel_size > 0, "quantize",
                        "voxel size " + std::to_string(voxel_size) + " must be finite > 0");
    require_coordinates(dimension >= 1, "quantize", "dimension < 1");
    const int cols = dimension + 1;
    std::vector<int32_t> rows(static_cast<size_t>(n * cols));
    constexpr double kMin = std::numeric_limits<int32_t>::min();
    constexpr double kMax = std::numeric_limits<int32_t>::max();
    for (int64_t i = 0; i < n; ++i) {
        const int64_t b = batch ? batch[i] : 0;
        require_coordinates(b >= 0 && b <= std::numeric_limits<int32_t>::max(), "quantize",
                            "point " + std::to_string(i) + " has batch index " + std::to_string(b));
        rows[static_cast<size_t>(i * cols)] = static_cast<int32_t>(b);
        for (int d = 0; d < dimension; ++d) {
            const double x = points[i * dimension + d];
            require_coordinates(std::isfinite(x), "quantize",
                                "point " + std::to_string(i) + " is not finite");
            const double v = std::floor(x / voxel_size);
            require_coordinates(v >= kMin && v <= kMax, "quantize",
                                "point " + std::to_string(i) + " axis " + std::to_string(d) +
                                    ": voxel index " + std::to_string(v) + " outside int32");
            rows[static_cast<size_t>(i * cols + d + 1)] = static_cast<int32_t>(v);
        }
    }
    return unique_rows(rows, dimension);
}

CoordinateSet strided(const CoordinateSet& in, const std::vector<int64_t>& stride) {
    require_coordinates(
        static_cast<int>(stride.size()) == in.dimension, "strided",
        std::to_string(stride.size()) + " strides for dimension " + std::to_string(in.dimension));
    const int cols = in.columns();
    std::vector<int64_t> ts(in.tensor_stride);
    for (int d = 0; d < in.dimension; ++d) {
        require_coordinates(stride[d] >= 1, "strided", "stride < 1");
        ts[d] *= stride[d];
    }
    std::vector<int32_t> rows(in.coords.size());
    for (int64_t i = 0; i < in.size(); ++i) {
        const int32_t* r = in.row(i);
        int32_t* o = rows.data() + i * cols;
        o[0] = r[0];
        for (int d = 0; d < in.dimension; ++d) {
            o[d + 1] = static_cast<int32_t>(floor_div(r[d + 1], ts[d]) * ts[d]);
        }
    }
    Quantization u = unique_rows(rows, in.dimension);
    u.coordinates.tensor_stride = ts;
    return std::move(u.coordinates);
}

}  // namespace gmf::models::sparse
