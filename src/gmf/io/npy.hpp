// SPDX-License-Identifier: MIT
// NumPy's .npy format (numpy.lib.format): magic "\x93NUMPY", version 1.0 / 2.0 / 3.0, a Python
// dict literal {'descr': '<f4', 'fortran_order': False, 'shape': (N, D), } padded with spaces and
// ended by '\n', then the raw array. It is what PointDSC, FCGF and GeoTransformer dump (descriptor
// caches, reference tensors), so gmf reads it without Python.
//
// Read: numeric dtypes b1, i1, i2, i4, i8, u1, u2, u4, u8, f4, f8, either byte order, C or Fortran
// order (Fortran is transposed to C order on read), any rank including 0-d. Refused with a
// FormatError naming the file: object arrays ('O': pickled Python objects), structured, string,
// complex, float16 and datetime dtypes.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace gmf::io {

enum class NpyDtype { Bool, Int8, Int16, Int32, Int64, UInt8, UInt16, UInt32, UInt64, Float32, Float64 };

// 1, 2, 4 or 8.
std::size_t npy_item_size(NpyDtype t);
// NumPy's little-endian descr: "|b1", "<i4", "<f8", ...
std::string npy_descr(NpyDtype t);

// One array, always held in C order and in this machine's (little-endian) byte order, whatever
// the file had. Accessors convert and throw FormatError naming `name` (the file, or "file.npz:key")
// when the dtype or shape does not fit the request.
struct NpyArray {
    NpyDtype dtype = NpyDtype::Float64;
    std::vector<std::size_t> shape;   // empty: a 0-d scalar (one element)
    std::vector<std::uint8_t> data;   // size() * npy_item_size(dtype) bytes, C order
    std::string name;                 // for messages

    std::size_t ndim() const { return shape.size(); }
    std::size_t size() const;                       // product of shape (1 for 0-d)
    std::string shape_string() const;               // "(3, 4)", "(5,)", "()" as Python prints it

    // Element i (C order) as double. Every dtype converts; int64 / uint64 magnitudes above 2^53
    // throw, since the double would silently differ from the stored integer.
    double value(std::size_t i) const;
    std::vector<double> to_doubles() const;
    // Integer and bool dtypes only (a float array throws, naming its dtype); uint64 above
    // INT64_MAX throws.
    std::vector<std::int64_t> to_int64s() const;

    // A 2-D array as an N x D matrix, (i, j) = a[i, j]. Leading axes of length 1 are dropped
    // first, so a (1, N, D) PyTorch dump reads as N x D; a 1-D array of length N is N x 1.
    // `cols` >= 0 also requires D == cols. Other ranks throw naming the shape.
    Eigen::MatrixXd to_matrix_d(Eigen::Index cols = -1) const;
    // As to_matrix_d, in float: float32 exactly; float64 rounded to nearest (a finite value
    // beyond float's range throws); integers only when exactly representable (|v| <= 2^24).
    Eigen::MatrixXf to_matrix_f(Eigen::Index cols = -1) const;
    // A 0-d array, or any array of exactly one element.
    double scalar() const;

    // Builders for the writers (C order).
    static NpyArray from_matrix(const Eigen::MatrixXf& m);  // float32, shape (rows, cols)
    static NpyArray from_matrix(const Eigen::MatrixXd& m);  // float64, shape (rows, cols)
    // `values` in C order; throws InvalidArgument when their number does not match `shape`.
    static NpyArray from_values(std::vector<std::size_t> shape, const std::vector<float>& values);
    static NpyArray from_values(std::vector<std::size_t> shape, const std::vector<double>& values);
    static NpyArray from_values(std::vector<std::size_t> shape,
                                const std::vector<std::int32_t>& values);
    static NpyArray from_values(std::vector<std::size_t> shape,
                                const std::vector<std::int64_t>& values);
    static NpyArray from_values(std::vector<std::size_t> shape,
                                const std::vector<std::uint8_t>& values);
};

// Parses one .npy image. `name` is used in messages. Errors (FormatError): bad magic, unknown
// version, truncated header, a header dict that does not parse or lacks a key, unsupported or
// object dtype, data size that does not match shape x item size (short or trailing bytes).
NpyArray parse_npy(std::string_view bytes, const std::string& name);
NpyArray read_npy(const std::filesystem::path& path);

// The .npy image of `a`: version 1.0 (2.0 only when the header exceeds 65535 bytes), '<' byte
// order, C order, header padded so the data starts at a multiple of 64 bytes, as NumPy >= 1.17
// writes it. Throws InvalidArgument when data.size() does not match the shape.
std::string format_npy(const NpyArray& a);
void write_npy(const std::filesystem::path& path, const NpyArray& a);

}  // namespace gmf::io
