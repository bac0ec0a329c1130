// SPDX-License-Identifier: MIT
// Scalars of the binary point formats (PLY, PCD, KITTI) read from and written to unaligned bytes
// in either byte order. memcpy keeps this free of alignment and aliasing UB (the fuzzers run
// UBSan).
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>

namespace gmf::io::detail {

enum class ScalarType {
    kInt8,
    kUInt8,
    kInt16,
    kUInt16,
    kInt32,
    kUInt32,
    kInt64,
    kUInt64,
    kFloat32,
    kFloat64
};

inline std::size_t scalar_size(ScalarType t) {
    switch (t) {
        case ScalarType::kInt8:
        case ScalarType::kUInt8:
            return 1;
        case ScalarType::kInt16:
        case ScalarType::kUInt16:
            return 2;
        case ScalarType::kInt32:
        case ScalarType::kUInt32:
        case ScalarType::kFloat32:
            return 4;
        case ScalarType::kInt64:
        case ScalarType::kUInt64:
        case ScalarType::kFloat64:
            return 8;
    }
    return 1;
}

inline bool is_float_type(ScalarType t) {
    return t == ScalarType::kFloat32 || t == ScalarType::kFloat64;
}

// True on the big-endian hosts this code never met; the branch folds away on little-endian ones.
constexpr bool kHostBigEndian = __BYTE_ORDER__ == __ORDER_BIG_ENDIAN__;

// The raw bits of a scalar of `size` bytes in host order.
inline std::uint64_t load_bits(const char* p, std::size_t size, bool big_endian) {
    unsigned char b[8];
    std::memcpy(b, p, size);
    if (big_endian != kHostBigEndian) {
        for (std::size_t i = 0; i < size / 2; ++i) {
            const unsigned char t = b[i];
            b[i] = b[size - 1 - i];
            b[size - 1 - i] = t;
        }
    }
    switch (size) {
        case 1: {
            std::uint8_t v;
            std::memcpy(&v, b, 1);
            return v;
        }
        case 2: {
            std::uint16_t v;
            std::memcpy(&v, b, 2);
            return v;
        }
        case 4: {
            std::uint32_t v;
            std::memcpy(&v, b, 4);
            return v;
        }
        default: {
            std::uint64_t v;
            std::memcpy(&v, b, 8);
            return v;
        }
    }
}

// The value of a scalar as double (64-bit integers above 2^53 round, which no coordinate needs).
inline double load_scalar(const char* p, ScalarType t, bool big_endian) {
    const std::uint64_t bits = load_bits(p, scalar_size(t), big_endian);
    switch (t) {
        case ScalarType::kInt8:
            return static_cast<std::int8_t>(static_cast<std::uint8_t>(bits));
        case ScalarType::kUInt8:
            return static_cast<std::uint8_t>(bits);
        case ScalarType::kInt16:
            return static_cast<std::int16_t>(static_cast<std::uint16_t>(bits));
        case ScalarType::kUInt16:
            return static_cast<std::uint16_t>(bits);
        case ScalarType::kInt32:
            return static_cast<std::int32_t>(static_cast<std::uint32_t>(bits));
        case ScalarType::kUInt32:
            return static_cast<std::uint32_t>(bits);
        case ScalarType::kInt64:
            return static_cast<double>(static_cast<std::int64_t>(bits));
        case ScalarType::kUInt64:
            return static_cast<double>(bits);
        case ScalarType::kFloat32: {
            const std::uint32_t u = static_cast<std::uint32_t>(bits);
            float f;
            std::memcpy(&f, &u, 4);
            return f;
        }
        case ScalarType::kFloat64: {
            double d;
            std::memcpy(&d, &bits, 8);
            return d;
        }
    }
    return 0.0;
}

// The float32 nearest to v, as a text reader stores a float property. Values that round beyond
// FLT_MAX become +-inf, as IEEE rounding gives (the C++ conversion itself would be undefined), and
// NaN stays NaN, so the callers' finiteness checks see them. 2^128 - 2^103 is FLT_MAX plus half an
// ulp: from there on (ties to even) the nearest float is infinity.
inline double round_to_float32(double v) {
    if (std::abs(v) >= 0x1.ffffffp127) return std::copysign(HUGE_VAL, v);
    return static_cast<float>(v);
}

// Appends the bytes of a host-order value in the requested byte order.
template <typename T>
void append_scalar(std::string* out, T value, bool big_endian) {
    char b[sizeof(T)];
    std::memcpy(b, &value, sizeof(T));
    if (big_endian != kHostBigEndian) {
        for (std::size_t i = 0; i < sizeof(T) / 2; ++i) {
            const char t = b[i];
            b[i] = b[sizeof(T) - 1 - i];
            b[sizeof(T) - 1 - i] = t;
        }
    }
    out->append(b, sizeof(T));
}

}  // namespace gmf::io::detail
